"""The main job (`netlfd run`) and the LASA demonstration (`netlfd demo lasa`) end to end."""

import json

import numpy as np
from typer.testing import CliRunner

from netlfd.cli import app
from netlfd.models import load
from netlfd.studies.lasa import LasaConfig, closest_point_rmse, load_lasa, run_lasa


def test_lasa_data_is_the_real_data_set():
    demos, dt = load_lasa("CShape", 100)
    assert len(demos) == 7 and all(d.shape == (100, 4) for d in demos)
    assert np.allclose([d[-1, :2] for d in demos], 0.0, atol=1e-6)  # LASA demos end at the origin
    assert 0 < dt < 0.1


def test_down_weighting_the_degraded_demo_improves_the_reproduction(tmp_path):
    summary = run_lasa(tmp_path, config=LasaConfig(n_samples=120, candidates=(6, 8)))
    written = json.loads((tmp_path / "summary.json").read_text())
    rep = written["reproduction"]
    assert rep["weighted"]["rmse_mm"] < rep["unweighted"]["rmse_mm"]
    assert rep["weighted"]["rmse_mm"] < 2.0  # mm, on a letter about 80 mm tall
    assert (tmp_path / "lasa.png").stat().st_size > 10_000
    assert load(tmp_path / "hsmm_weighted.npz").n_states == written["n_states"]
    assert "weighted" in summary


def test_closest_point_rmse():
    ref = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert closest_point_rmse(ref, ref) == 0.0
    assert np.isclose(closest_point_rmse(ref, ref + [0.0, 2.0]), 2.0)


def test_cli_run(tmp_path):
    result = CliRunner().invoke(app, ["demo", "lasa", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert str(tmp_path.resolve()) in result.output


def test_cli_main_job_runs_netlfd_end_to_end(tmp_path):
    out = tmp_path / "run"
    result = CliRunner().invoke(app, ["run", "--out", str(out), "--participants", "1", "--workers", "1"])
    assert result.exit_code == 0, result.output
    for method in ("No-Weight", "HSSIM", "ForceRMSE_LF", "1-RATE", "Delay_w", "Oracle"):
        assert method in result.output
    assert (out / "report.md").exists() and (out / "figures" / "boxplots_constant.png").exists()
    assert str(out.resolve()) in result.output


def test_cli_refuses_bad_main_job_options(tmp_path):
    a_file = tmp_path / "x"
    a_file.write_text("")
    for args in (["--out", str(a_file)], ["--seed", "-1"], ["--participants", "0"]):
        result = CliRunner().invoke(app, ["run", *args])
        assert result.exit_code == 2, (args, result.output)
        assert "Traceback" not in result.output
