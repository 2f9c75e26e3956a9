"""The student network, its losses and its ONNX export (PyTorch; training machines only).

Submodules are imported by name: ``learning.model``, ``learning.losses``, ``learning.export``.
"""
