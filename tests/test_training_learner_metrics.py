"""The learner's metrics in a campaign record: binned from TensorBoard, kept across machines."""

from __future__ import annotations

from pathlib import Path

from airhockey_training.learner_metrics import (
    COLUMNS,
    FILE,
    binned,
    merged,
    read_rows,
    read_scalars,
    render,
)


def write_events(tb: Path, points: dict[str, list[tuple[int, float]]]) -> None:
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(tb))
    for tag, values in points.items():
        for step, value in values:
            writer.add_scalar(tag, value, step)
    writer.close()


def test_when_the_run_logged_train_scalars_expect_per_bin_means_of_the_kept_tags(tmp_path):
    tb = tmp_path / "tb"
    write_events(
        tb,
        {
            "train/policy_std": [(1000, 0.8), (19000, 0.6), (21000, 0.5)],
            "train/adv_abs": [(1000, 0.02), (21000, float("nan"))],
            "episode/reward": [(1000, 1.0)],  # not a learner metric: left out
        },
    )
    rows = binned(read_scalars(tb), bin_steps=20_000)
    assert [r["env_step"] for r in rows] == [0, 20_000]
    assert rows[0]["policy_std"] == 0.7 and rows[0]["adv_abs"] == 0.02 and rows[0]["points"] == 2
    assert rows[1]["policy_std"] == 0.5 and rows[1]["adv_abs"] == ""  # NaN dropped
    assert "reward" not in rows[0]


def test_when_a_fresh_machine_logs_from_a_later_step_expect_the_earlier_rows_kept(tmp_path):
    old = tmp_path / "old"
    write_events(old, {"train/policy_std": [(1000, 0.9), (41000, 0.8)]})
    path = tmp_path / FILE
    path.write_text(render(binned(read_scalars(old))))
    new = tmp_path / "new"  # the continued run's own event files: from 45,000 env steps on
    write_events(new, {"train/policy_std": [(45000, 0.4), (61000, 0.3)]})
    rows = merged(read_rows(path), binned(read_scalars(new)))
    assert [(r["env_step"], float(r["policy_std"])) for r in rows] == [
        (0, 0.9),
        (40_000, 0.4),  # the bin both cover is the new logs'
        (60_000, 0.3),
    ]
    assert render(rows).splitlines()[0] == ",".join(COLUMNS)


def test_when_there_are_no_logs_expect_a_header_only_file_and_no_rows(tmp_path):
    assert binned(read_scalars(tmp_path / "missing")) == []
    assert read_rows(tmp_path / FILE) == []
    assert render([]).strip() == ",".join(COLUMNS)


def test_when_an_event_file_is_torn_expect_it_left_out_and_the_others_read(tmp_path):
    tb = tmp_path / "tb"
    write_events(tb, {"train/policy_std": [(1000, 0.8)]})
    (tb / "events.out.tfevents.9999999999.torn").write_bytes(b"\x00\x01 not an event file")
    rows = binned(read_scalars(tb))
    assert [(r["env_step"], r["policy_std"]) for r in rows] == [(0, 0.8)]
