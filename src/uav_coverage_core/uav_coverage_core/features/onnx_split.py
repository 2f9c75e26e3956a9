"""The student's ONNX graph cut in two at the spatial encoder's pooled output (pure Python:
no ``onnx`` package, so a drone needs only numpy and onnxruntime).

The spatial encoder (three conv blocks and the global average pooling, ``learning.model``) reads
only the ``spatial`` input, which the earlier UAVs' claims do not change; it is most of the
network's time. ``split_spatial`` cuts the exported graph into

- ``spatial``: the nodes the pooled tensor (the one ``ReduceMean`` fed by ``spatial`` alone)
  depends on; input ``spatial``, output the pooled tensor (batch, channels);
- ``head``: every other node; the other inputs the network reads, the pooled tensor as an
  input, and the network's outputs,

so the policy node can run the first while it waits for the UAVs ahead. Each part keeps the
original nodes, initializers and attributes byte for byte (the protobuf fields are copied, not
re-encoded); ``planners.student`` checks at load that the two parts give the whole network's
``q`` bit for bit and otherwise runs the whole network.

Protobuf wire format (ONNX ``ModelProto``): field 7 the graph; ``GraphProto`` fields 1 node,
5 initializer, 11 input, 12 output, 13 value_info; ``NodeProto`` 1 input, 2 output, 4 op_type;
``TensorProto`` 8 name; ``ValueInfoProto`` 1 name.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

SPATIAL_INPUT = "spatial"
POOL_OP = "ReduceMean"


@dataclass(frozen=True)
class SplitModel:
    """The two parts (serialized ``ModelProto``s) and the name of the pooled tensor."""

    spatial: bytes
    head: bytes
    pooled: str


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        if not b & 0x80:
            return value, i
        shift += 7


def _fields(buf: bytes) -> list[tuple[int, object, bytes]]:
    """``(field number, value, the field's raw bytes)`` of a message; the value of a
    length-delimited field is its payload, of a varint its int, else its raw bytes."""
    out, i = [], 0
    while i < len(buf):
        start = i
        key, i = _varint(buf, i)
        num, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(buf, i)
        elif wire == 2:
            n, i = _varint(buf, i)
            value, i = buf[i:i + n], i + n
        elif wire in (1, 5):
            n = 8 if wire == 1 else 4
            value, i = buf[i:i + n], i + n
        else:
            raise ValueError(f"unsupported protobuf wire type {wire}")
        out.append((num, value, buf[start:i]))
    return out


def _encode_varint(n: int) -> bytes:
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _field(num: int, payload: bytes) -> bytes:
    """A length-delimited field."""
    return _encode_varint(num << 3 | 2) + _encode_varint(len(payload)) + payload


def _strings(msg: bytes, num: int) -> list[str]:
    return [v.decode() for n, v, _ in _fields(msg) if n == num]


def _name(msg: bytes, num: int) -> str:
    names = _strings(msg, num)
    return names[0] if names else ""


def _ancestors(nodes: list, producer: dict[str, int], start: int) -> set[int]:
    seen, stack = set(), [start]
    while stack:
        k = stack.pop()
        if k in seen:
            continue
        seen.add(k)
        stack += [producer[t] for t in nodes[k][1] if t in producer]
    return seen


def split_spatial(model: bytes) -> Optional[SplitModel]:
    """The two parts of ``model`` (module docstring), or None when its graph has no such
    clean cut: not exactly one ``ReduceMean`` fed by ``spatial`` alone, another tensor of the
    spatial part read by the rest, or no recorded type of the pooled tensor."""
    top = _fields(model)
    graphs = [v for n, v, _ in top if n == 7]
    if len(graphs) != 1:
        return None
    gf = _fields(graphs[0])
    nodes = []                                    # (raw field, inputs, outputs, op_type)
    for n, v, raw in gf:
        if n == 1:
            nodes.append((raw, _strings(v, 1), _strings(v, 2), _name(v, 4)))
    inits = {_name(v, 8): raw for n, v, raw in gf if n == 5}
    inputs = [(_name(v, 1), raw, v) for n, v, raw in gf if n == 11]
    infos = {_name(v, 1): (raw, v) for n, v, raw in gf if n == 13}
    graph_inputs = {name for name, _, _ in inputs if name not in inits}
    producer = {t: k for k, nd in enumerate(nodes) for t in nd[2]}
    cuts = []
    for k, (_, _, outs, op) in enumerate(nodes):
        if op != POOL_OP:
            continue
        part = _ancestors(nodes, producer, k)
        reads = {t for j in part for t in nodes[j][1] if t in graph_inputs}
        if reads == {SPATIAL_INPUT}:
            cuts.append((k, part))
    if len(cuts) != 1:
        return None
    k, part = cuts[0]
    pooled = nodes[k][2][0]
    made = {t for j in part for t in nodes[j][2]}
    rest = [j for j in range(len(nodes)) if j not in part]
    crossing = {t for j in rest for t in nodes[j][1] if t in made}
    outputs = {_name(v, 1) for n, v, _ in gf if n == 12}
    if crossing != {pooled} or outputs & made or pooled not in infos:
        return None
    pooled_info = infos[pooled][1]

    def graph(keep: list[int], ins: list[bytes], outs: list[bytes]) -> bytes:
        reads = {t for j in keep for t in nodes[j][1]}
        makes = {t for j in keep for t in nodes[j][2]}
        body = [nodes[j][0] for j in keep]
        body += [raw for name, raw in inits.items() if name in reads]
        body += ins + outs
        body += [raw for name, (raw, _) in infos.items() if name in makes and name != pooled]
        body += [raw for n, _, raw in gf if n not in (1, 5, 11, 12, 13)]
        return b"".join(body)

    def model_with(graph_bytes: bytes) -> bytes:
        return b"".join(_field(7, graph_bytes) if n == 7 else raw for n, _, raw in top)

    head_reads = {t for j in rest for t in nodes[j][1]}
    spatial = graph(sorted(part), [raw for name, raw, _ in inputs if name == SPATIAL_INPUT],
                    [_field(12, pooled_info)])
    head = graph(rest, [raw for name, raw, _ in inputs
                        if name in head_reads and name not in inits] + [_field(11, pooled_info)],
                 [raw for n, _, raw in gf if n == 12])
    return SplitModel(model_with(spatial), model_with(head), pooled)
