"""bench/reports.py: the measured tables of docs/performance.md and docs/accuracy.md are
written from the benchmarks' reports, stamped, and nothing else on a page changes."""
import csv
import importlib.util
import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("reports", REPO / "bench" / "reports.py")
reports = importlib.util.module_from_spec(spec)
spec.loader.exec_module(reports)

STAMP = {"date": "2026-12-24", "commit": "abc1234", "machine": "a test machine", "command": "bench_x --fast"}


def test_a_stamped_report_replaces_its_table_and_an_unmeasured_one_keeps_its_own(tmp_path):
    (tmp_path / "tracker_latency.csv").write_text("case,p50_us\npty,12.5\nbx_4_tools,30.1\n")
    page = tmp_path / "page.md"
    kept = "<!-- report: capture_cost -->\nold table, old stamp\n<!-- end report -->\n"
    page.write_text("# Title\n\nprose\n\n<!-- report: tracker_latency -->\nstale\n<!-- end report -->\n\n" + kept)
    assert reports.write_page(page, tmp_path, {"tracker_latency": STAMP}) == ["tracker_latency"]
    assert page.read_text() == (
        "# Title\n\nprose\n\n<!-- report: tracker_latency -->\n"
        "_Measured 2026-12-24 at commit `abc1234` by `bench_x --fast`, on a test machine._\n\n"
        "| case | p50 us |\n|---|---|\n| pty | 12.5 |\n| bx_4_tools | 30.1 |\n<!-- end report -->\n\n" + kept)
    # Written again from the same report, the page is the same.
    before = page.read_text()
    reports.write_page(page, tmp_path, {"tracker_latency": STAMP})
    assert page.read_text() == before


def test_a_report_no_benchmark_writes_is_refused_naming_the_page(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("<!-- report: liver_speed -->\nx\n<!-- end report -->\n")
    with pytest.raises(SystemExit, match="page.md: report 'liver_speed' is written by no benchmark"):
        reports.write_page(page, tmp_path, {})


def test_a_table_left_open_is_refused(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("<!-- report: capture_cost -->\nx\n")
    with pytest.raises(SystemExit, match="without its '<!-- end report -->'"):
        reports.write_page(page, tmp_path, {})


def test_the_main_jobs_metrics_become_the_overlay_errors_table(tmp_path):
    spread = lambda n, mean: {"count": n, "mean": mean, "p95": 2 * mean, "max": 3 * mean, "p50": mean, "p99": mean}
    (tmp_path / "main_job.json").write_text(json.dumps({
        "overlay_error_px": spread(500, 5.0), "overlay_error_mm": spread(500, 1.25),
        "overlay_error_parts_px": {"tracker": spread(250, 0.5), "timing": spread(250, 0.0),
                                   "calibration": spread(250, 4.75)}}))
    reports.main_job_overlay(tmp_path)
    with open(tmp_path / "main_job_overlay.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["error"] for r in rows] == ["total", "tracker alone", "timing alone", "calibration alone"]
    assert rows[0] == {"error": "total", "samples": "500", "mean_px": "5.000", "p95_px": "10.000",
                       "max_px": "15.000", "mean_mm": "1.250"}
    assert rows[3]["mean_px"] == "4.750" and rows[3]["mean_mm"] == ""


@pytest.mark.parametrize("text,sentence", [
    ("{not json", "stamps.json: not JSON"),
    ('{"capture_cost": {"date": "2026-12-24"}}', "stamps.json: each report needs its command, commit, date, machine"),
    ("[1, 2]", "stamps.json: each report needs its"),
])
def test_a_broken_stamps_file_is_refused_naming_it(tmp_path, text, sentence):
    (tmp_path / "stamps.json").write_text(text)
    with pytest.raises(SystemExit, match=sentence):
        reports.read_stamps(tmp_path)


@pytest.mark.parametrize("page", reports.PAGES)
def test_every_table_the_docs_mark_is_a_report_a_benchmark_writes(page, tmp_path):
    copy = tmp_path / Path(page).name
    copy.write_text((REPO / page).read_text())
    assert reports.write_page(copy, tmp_path, {}) == []
    assert copy.read_text() == (REPO / page).read_text()
