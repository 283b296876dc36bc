"""Run records: the small files of a run and its TensorBoard scalars as one CSV."""

from __future__ import annotations

import csv

import pytest
from airhockey_training.records import export_record


def _fake_run(root):
    from torch.utils.tensorboard import SummaryWriter

    root.mkdir()
    (root / "progress.json").write_text('{"env_steps": 200}')
    (root / "config.yaml").write_text("strategy: balanced\n")
    writer = SummaryWriter(str(root / "tb"))
    writer.add_scalar("train/loss_bc", 2.0, 100)
    writer.add_scalar("train/loss_bc", 1.5, 200)
    writer.add_scalar("episode/reward", -1.0, 150)
    writer.close()
    (root / "learner.pt").write_bytes(b"weights")


def test_when_run_is_recorded_expect_small_files_and_scalars_csv_but_no_weights(tmp_path):
    run, dest = tmp_path / "run", tmp_path / "record"
    _fake_run(run)
    written = export_record(run, dest)
    assert written == ["config.yaml", "progress.json", "scalars.csv"]
    assert not (dest / "learner.pt").exists()
    rows = list(csv.DictReader((dest / "scalars.csv").open()))
    assert [r["env_step"] for r in rows] == ["100", "150", "200"]
    assert [r["train/loss_bc"] for r in rows] == ["2", "", "1.5"]
    assert [r["episode/reward"] for r in rows] == ["", "-1", ""]


def test_when_folder_is_not_a_run_expect_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="not a run directory"):
        export_record(tmp_path, tmp_path / "record")
