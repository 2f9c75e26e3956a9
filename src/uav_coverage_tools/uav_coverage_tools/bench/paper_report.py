"""The paper suite's numbers (``summarize``) and its REPORT.md (``report_markdown``).

Means of steps count a mission that missed tau at its ``max_steps``. The geometric means are
over every Table III mission: ``steps / lower bound`` (the area bound, at least 1) and
``steps / greedy steps`` on the same row and start. The paper's published steps (one number
per row) are compared with the row's lower bound and the row's mean greedy steps.
"""
from __future__ import annotations

import math
import platform

import numpy as np

from uav_coverage_core.scenario.table3 import TABLE3
from .common import fmt, geomean, markdown_table, mean_steps, select
from uav_coverage_core.workspace import shown_path

TARGET_VS_BOUND = 1.8          # issue 6: student <= 1.8x the area lower bound
TARGET_ROWS_AHEAD = 6          # ... and ahead of the paper's LLM on >= 6 of 7 rows
TARGET_VS_TEACHER = 1.05       # issue 5: student <= 1.05x its teacher (geometric mean)
TARGET_VS_GREEDY = 0.85        # ... and <= 0.85x the frontier greedy planner


def _column(method: str) -> str:
    return "leave_out" if method.startswith("leave_out_") else method


def _steps_by_start(runs: list[dict], method: str) -> dict:
    """``{(row, seed): steps counted}`` of ``method``'s Table III missions."""
    return {(r["row"], r["seed"]): r["steps_counted"] for r in runs if r["method"] == method}


def summarize(results: list[dict], methods, cfg) -> dict:
    """Plain data for the report (also written to results.json)."""
    t3 = select(results, group="table3")
    names = [m.name for m in methods.compared()]
    rows = []
    for ri, row in enumerate(TABLE3):
        runs = select(t3, row=ri)
        cells = {}
        for r in runs:
            cells.setdefault(_column(r["method"]), []).append(r)
        rows.append({
            "row": ri, "grid": f"{row.width}x{row.height}", "radii": list(row.radii),
            "missing": row.missing, "paper_llm": row.paper_llm_steps,
            "paper_model": row.paper_model_steps,
            "lower_bound": float(np.mean([r["lower_bound"] for r in runs])) if runs else math.nan,
            "methods": {k: {"mean": mean_steps(v), "missed": sum(not r["reached"] for r in v),
                            "runs": len(v), "method": v[0]["method"]} for k, v in cells.items()},
        })
    greedy, teacher = _steps_by_start(t3, "greedy"), _steps_by_start(t3, "teacher")
    summary = {}
    for col in names + (["leave_out"] if methods.leave_out else []):
        runs = [r for r in t3 if _column(r["method"]) == col]
        if not runs:
            continue
        ahead = [row for row in rows if col in row["methods"]
                 and row["methods"][col]["mean"] < row["paper_llm"]]
        summary[col] = {
            "vs_lower_bound": geomean(r["steps_counted"] / max(r["lower_bound"], 1) for r in runs),
            "vs_greedy": geomean(r["steps_counted"] / max(greedy[(r["row"], r["seed"])], 1)
                                 for r in runs),
            "vs_teacher": geomean(r["steps_counted"] / max(teacher[(r["row"], r["seed"])], 1)
                                  for r in runs) if teacher else math.nan,
            "rows_ahead_of_paper_llm": len(ahead),
            "rows": sum(col in row["methods"] for row in rows),
            "missions": len(runs), "missed": sum(not r["reached"] for r in runs),
            "violations": sum(r["violations"] for r in runs),
            "decision_ms_median": float(np.median([r["decision_ms"] for r in runs])),
        }
    published = {}
    for key, label in (("paper_llm", "paper LLM (published)"),
                       ("paper_model", "paper model (published)")):
        published[key] = {
            "label": label,
            "vs_lower_bound": geomean(row[key] / max(row["lower_bound"], 1) for row in rows),
            "vs_greedy": geomean(row[key] / max(row["methods"]["greedy"]["mean"], 1)
                                 for row in rows if "greedy" in row["methods"]),
        }

    def by(group: str, key: str) -> dict:
        out: dict = {}
        for r in select(results, group=group):
            out.setdefault(str(r.get(key)), {}).setdefault(r["method"], []).append(r)
        return {k: {meth: {"mean": mean_steps(v), "missed": sum(not x["reached"] for x in v),
                           "steps": [x["steps_counted"] for x in v], "runs": len(v)}
                    for meth, v in d.items()} for k, d in out.items()}

    singles = {g: {r["method"]: {"steps": r["steps"], "steps_counted": r["steps_counted"],
                                 "lower_bound": r["lower_bound"],
                                 "final_coverage": r["final_coverage"]}
                   for r in select(results, group=g)} for g in ("fig5", "fig6c", "fig7", "fig8")}
    return {"table3": rows, "summary": summary, "published": published,
            "fig4": by("fig4", "episode"), "fig9": by("fig9", "config"),
            "density": by("density", "density"), "singles": singles,
            "violations": int(sum(r["violations"] for r in results)),
            "starts": cfg.starts, "quick": cfg.quick, "notes": list(methods.notes),
            "machine": f"{platform.machine()}, Python {platform.python_version()}"}


def _cell(entry) -> str:
    if entry is None:
        return "-"
    return f"{fmt(entry['mean'])} ({entry['missed']})"


def _status(ok) -> str:
    return "not measured" if ok is None else ("met" if ok else "MISSED")


def _training_note(training) -> str:
    """How long this run spent training the leave-N-out students (or that it reused them)."""
    if not training:
        return ". "
    if any(r.get("status") != "done before" for r in training.get("students", {}).values()):
        return f", after {training['wall_s']:.0f} s training the leave-N-out students. "
    return ("; the leave-N-out students were trained by an earlier run and reused (their "
            "training times are in the Leave-N-out training section). ")


def report_markdown(data: dict, methods, cfg) -> str:
    has_student = methods.student is not None
    has_lo = bool(methods.leave_out)
    primary = methods.primary.title
    lines = ["# The paper's experiments (Section IV), rerun headless", ""]
    lines.append(f"`uav-coverage bench --suite paper{' --quick' if cfg.quick else ''} "
                 f"--starts {cfg.starts}`: {data['missions']} missions on {cfg.workers} worker "
                 f"processes in {data['wall_s']:.0f} s ({data['machine']})"
                 + _training_note(data.get("leave_out_training"))
                 + f"{'A quick run: fewer starts, trials and densities than the full suite. ' if cfg.quick else ''}"
                 "Steps are the first step with C(t) >= tau = 0.99; **a mission that missed tau "
                 "counts at its step limit (max_steps) in every mean**, and the number that "
                 f"missed is given in brackets. Violations over all missions: {data['violations']}.")
    lines.append("")
    lines += [f"- {n}" for n in data["notes"]]
    lines += ["", "## Table III", "",
              f"Seven configurations x {cfg.starts} random starts (seeds 0..{cfg.starts - 1}), no "
              "obstacles, 300-step limit. Mean steps (missed runs). The paper's columns are its "
              "published numbers (one episode per row).", ""]
    header = ["row", "grid", "radii", "paper LLM", "paper model", "teacher"]
    header += ["student"] if has_student else []
    header += ["leave-N-out student"] if has_lo else []
    header += ["frontier greedy", "sweep", "lower bound"]
    body = []
    for row in data["table3"]:
        ms = row["methods"]
        cells = [str(row["row"]), row["grid"], ",".join(map(str, row["radii"])),
                 str(row["paper_llm"]), str(row["paper_model"]), _cell(ms.get("teacher"))]
        if has_student:
            cells.append(_cell(ms.get("student")))
        if has_lo:
            cells.append(_cell(ms.get("leave_out")) + (f" N={row['missing']}"
                                                       if "leave_out" in ms else ""))
        cells += [_cell(ms.get("greedy")), _cell(ms.get("sweep")), fmt(row["lower_bound"])]
        body.append(cells)
    lines += [markdown_table(header, body), ""]
    lines += leave_out_section(data.get("leave_out_training"))
    if not has_student:
        lines.append("Student and leave-N-out columns: skipped (no model files; see the notes).")
        lines.append("")
    lines += ["## Summary: one line per method", "",
              f"Geometric means over every Table III mission ({cfg.starts} starts x 7 rows); "
              "the published rows against the row's lower bound and mean greedy steps.", ""]
    labels = {m.name: m.title for m in methods.compared()}
    labels["leave_out"] = "leave-N-out student"
    srows = []
    for col, s in data["summary"].items():
        srows.append([labels.get(col, col), f"{s['vs_lower_bound']:.3f}", f"{s['vs_greedy']:.3f}",
                      f"{s['vs_teacher']:.3f}",
                      f"{s['rows_ahead_of_paper_llm']}/{s['rows']}", str(s["missed"]),
                      str(s["violations"]), f"{s['decision_ms_median']:.2f}"])
    for p in data["published"].values():
        srows.append([p["label"], f"{p['vs_lower_bound']:.3f}", f"{p['vs_greedy']:.3f}",
                      "-", "-", "-", "-", "-"])
    lines += [markdown_table(["method", "steps / lower bound", "steps / greedy", "steps / teacher",
                              "rows ahead of paper LLM", "missed", "violations",
                              "team decision [ms, median]"], srows), ""]
    for col, s in data["summary"].items():
        lines.append(f"- {labels.get(col, col)}: {s['vs_lower_bound']:.2f}x the lower bound (max(area, travel)), "
                     f"{s['vs_greedy']:.2f}x frontier greedy")
    st = data["summary"].get("student")
    ok_lb = None if st is None else st["vs_lower_bound"] <= TARGET_VS_BOUND
    ok_rows = None if st is None else st["rows_ahead_of_paper_llm"] >= TARGET_ROWS_AHEAD
    ok_t = None if st is None else st["vs_teacher"] <= TARGET_VS_TEACHER
    ok_g = None if st is None else st["vs_greedy"] <= TARGET_VS_GREEDY
    lines += ["", f"Targets: student <= {TARGET_VS_BOUND}x the lower bound: {_status(ok_lb)}; "
              f"student ahead of the paper's LLM on >= {TARGET_ROWS_AHEAD} of 7 rows: "
              f"{_status(ok_rows)}; student <= {TARGET_VS_TEACHER}x its teacher: "
              f"{_status(ok_t)}; student <= {TARGET_VS_GREEDY}x frontier greedy: "
              f"{_status(ok_g)}.", ""]
    lines += _figures(data, methods, primary, cfg)
    return "\n".join(lines) + "\n"


def leave_out_section(training) -> list[str]:
    """REPORT.md's "Leave-N-out training" section (nothing when the suite trained none)."""
    if not training:
        return []
    studs = training["students"]
    total = sum(st["train_s"] for st in studs.values() if st.get("status") != "done before")
    out = ["## Leave-N-out training", "",
           f"One student per missing count N, trained by the suite on "
           f"`{shown_path(training['data'])}` (the expert episodes of `uav-coverage collect`) less "
           f"every episode that starts with N UAVs (`uav-coverage train --exclude-uavs N "
           f"--epochs {training['epochs']} --plan-kind {training.get('plan_kind', 'auto')} "
           f"--threads 1`, {training['jobs']} at a time: the lane plan of the suite's student), "
           "exported "
           f"to `{shown_path(training['model_dir'])}/leave_out_N.onnx`; the leave-N-out column "
           "of Table III "
           f"flies them. Training this run: {training['wall_s']:.0f} s wall ({total:.0f} s of "
           "epochs summed over the students); a student done before is reused.", ""]
    rows = []
    for n, st in studs.items():
        parts = [f"{p['episodes']} / {p['decisions']}" for p in
                 (st["split"][k] for k in ("train", "val", "test"))]
        top = [("-" if st.get(k) is None else f"{100 * st[k]:.1f}%")
               for k in ("val_top1", "test_top1")]
        rows.append([n, f"{st['excluded_episodes']} / {st['excluded_decisions']}", *parts,
                     str(st["epochs_run"]), str(st["best_epoch"]), *top,
                     f"{st['train_s']:.0f}", f"{st['wall_s']:.0f}", f"{st['export_s']:.0f}",
                     st["status"]])
    out += [markdown_table(["N", "left out (episodes / decisions)", "train", "validation",
                            "test", "epochs", "best epoch", "val top-1", "test top-1",
                            "epochs [s]", "train wall [s]", "export [s]", "status"], rows),
            "", "Epochs [s]: the training epochs alone; train wall: the whole `train` process "
            "(loading, validation, final evaluation); export: `uav-coverage export`.", ""]
    return out


def _steps_table(group: dict, names: list[str], labels: dict, key_title: str,
                 keys_fmt=lambda k: k) -> str:
    rows = []
    for key, per in group.items():
        rows.append([keys_fmt(key)] + [_cell(per.get(n)) for n in names])
    return markdown_table([key_title] + [labels[n] for n in names], rows)


def _figures(data: dict, methods, primary: str, cfg) -> list[str]:
    labels = {m.name: m.title for m in methods.compared()}
    names = [m.name for m in methods.compared()]
    stand_in = "" if methods.student else (" No student model exists yet, so the teacher flies "
                                           "in its place (labelled so).")
    out = ["## Fig. 4: coverage on three held-out episodes", "",
           "Table II random scenarios the collector never draws (seeds >= 3e9); C(t) per method."
           + ("" if methods.student else " No student model exists yet: the teacher and the "
              "baselines only."), "", "![Fig. 4](fig4_coverage.png)", "",
           _steps_table(data["fig4"], names, labels, "episode"), ""]
    second = "student" if methods.student else "partition + sweep (no student model)"
    out += ["## Fig. 5: grid and paths at three steps", "",
            f"Teacher (top) beside the {second} (bottom), one held-out scenario, at a third, two "
            "thirds and the end of the teacher's mission.", "", "![Fig. 5](fig5_paths.png)", ""]
    for key, title, text in (
            ("fig6c", "Fig. 6c: 8 UAVs on 50x50", "Outside the training distribution (grid and "
             "team size)."),
            ("fig7", "Fig. 7: a UAV fails at step 15", "35x35, four UAVs; UAV 2 fails at the "
             "start of step 15 and the cells only it had covered are lost (lose_coverage)."),
            ("fig8", "Fig. 8: a radius-2 UAV joins mid-mission", "35x35, three UAVs; UAV 3 "
             "(radius 2) joins at step 10 in the far corner.")):
        single = data["singles"].get(key, {})
        rows = [[labels.get(n, n), fmt(s["steps"], 0) if s["steps"] is not None else
                 f"missed (C = {s['final_coverage']:.3f})", str(s["lower_bound"])]
                for n, s in single.items()]
        out += [f"## {title}", "", text + f" Paths: {primary}." + stand_in, "",
                f"![{title}]({key}.png)", "",
                markdown_table(["method", "steps", "lower bound"], rows), "",
                "(The lower bound is that of the starting team on the empty map.)", ""]
    f9_names = [n for n in names if any(n in per for per in data["fig9"].values())]
    out += ["## Fig. 9: consistency over random initialisations", "",
            f"{cfg.fig9_configs} random configurations (>= 3 UAVs) x {cfg.fig9_trials} trials, "
            f"{cfg.fig9_limit}-step limit. Mean steps (missed runs; a missed run counts as "
            f"{cfg.fig9_limit}).", "", "![Fig. 9](fig9_boxplot.png)", "",
            _steps_table(data["fig9"], f9_names, labels, "configuration",
                         lambda k: str(int(k) + 1)), ""]
    out += ["## Dynamic obstacle density", "",
            "30x30, radii 1, 2, 2, 3, moving obstacles (p = 0.3 per step) at these densities "
            f"[obstacles per cell], {cfg.density_seeds} seeds each, 300-step limit.", "",
            "![density](density.png)", "",
            _steps_table(data["density"], names, labels, "density", lambda k: f"{float(k):g}"), ""]
    return out
