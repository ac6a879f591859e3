"""The main job end to end, with every horizon shortened (t_scale) to keep the test quick."""
import json

from inpipe.report import make_report


def test_report_is_written_with_figures_and_claims(plant_fmu, controller_fmu, tmp_path):
    path = make_report(plant_fmu, controller_fmu, tmp_path, t_scale=0.02, progress=False)
    text = path.read_text()
    assert "## Claims" in text and "| claim | paper | measured here | verdict |" in text
    for fig in ("obstacle.png", "ramp.png", "disturbance.png", "domain_tracking.png", "domain_basin.png"):
        assert (tmp_path / fig).stat().st_size > 10_000
        assert f"]({fig})" in text
    # each scenario left its per-run CSVs and a summary
    for scn in ("obstacle", "ramp", "disturbance", "domain"):
        summary = json.loads((tmp_path / scn / "summary.json").read_text())
        assert summary["runs"] and all((tmp_path / scn).glob("*.csv"))
    # the claims rows carry measured values, and Table 2's unstable gain is reported as a failed run
    rows = [line for line in text.splitlines() if line.startswith("| ") and "verdict" not in line]
    assert len(rows) > 10
    assert "Table 2's pole-placement gain tracks the ramp" in text and "run failed" in text
