"""REPORT.md names no folder of the machine it was made on: paths inside the repository are
relative to it, others appear by name alone (the generator, and the committed report)."""
import re
from pathlib import Path

from uav_coverage_tools.bench.paper_report import leave_out_section, shown_path

ROOT = Path(__file__).resolve().parents[1]
ABSOLUTE = re.compile(r"(?<![\w.~])/(?:work|root|home|tmp|opt|var|Users|mnt)/")


def test_shown_path_is_repository_relative_or_a_name():
    assert shown_path(ROOT / "models") == "models"
    assert shown_path(ROOT / "models" / "leave_out_2.onnx") == "models/leave_out_2.onnx"
    assert shown_path("/somewhere/else/expert300") == "expert300"
    assert shown_path("data/expert300") == "data/expert300"


def test_the_leave_out_section_names_no_machine_folder(tmp_path):
    training = {"data": str(tmp_path / "expert300"), "model_dir": str(ROOT / "models"),
                "epochs": 6, "jobs": 2, "wall_s": 1.0, "students": {}}
    text = "\n".join(leave_out_section(training))
    assert "`expert300`" in text and "`models/leave_out_N.onnx`" in text
    assert not ABSOLUTE.search(text) and str(tmp_path) not in text


def test_the_committed_reports_name_no_machine_folder():
    for report in (ROOT / "reports").rglob("*.md"):
        bad = [line for line in report.read_text().splitlines() if ABSOLUTE.search(line)]
        assert bad == [], f"{report.relative_to(ROOT)}: {bad[:3]}"
