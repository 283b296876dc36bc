"""Keep one long training campaign going across jobs and fresh machines.

A training process dies with its job or machine (a time limit, a shut-down host), and the next
job may start on a fresh clone. So a stage of the campaign (one run directory, e.g.
hit_aggressive) leaves, at least hourly, a slim checkpoint committed to git under
experiments/records/campaign/<stage>/: learner.pt
(weights + optimiser, ~8 MB for size1m), progress.json, config.yaml, episodes.csv, curve.png,
policy/ (agent.json + agent.pt, ~3 MB), learner_metrics.csv (the learner's metrics per 20,000
env steps, from tb/) and snapshot.json (the stage's record, also gathered in
experiments/records/campaign/campaign.json). Not kept: replay.npz (a resume prefills a new
replay), history/, pool/ and tb/.

  snapshot  copy a consistent slim checkpoint of --run-dir into the stage folder; --commit
            commits that folder and campaign.json, and nothing else
  watch     snapshot (and with --commit commit) every --every-min minutes, the first time
            too, while process --pid (the trainer) runs, and once more after it has ended
  continue  restore the stage's slim checkpoint into --run-dir unless that already holds a
            checkpoint, then run train.py on it with every argument this script does not know
            (e.g. --task defend --steps 1500000 --no-progress); --every-min starts a watch of
            the run beside it (snapshots into --into, default --stage)

The stage record's counters are the run directory's totals (progress.json), its cpu_h the
trainer's training seconds times the run's processes (learner + env workers): cores held, not
measured CPU time.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from airhockey_training.campaign import (
    SnapshotConfig,
    SnapshotError,
    WatchConfig,
    commit,
    restore,
    snapshot,
    watch,
)
from airhockey_training.checkpoints import current
from airhockey_training.config import load_config
from airhockey_training.trainer import RunPaths

SELF = Path(__file__).resolve()
RECORDS = SELF.parent.parent / "experiments" / "records" / "campaign"
TRAIN = SELF.with_name("train.py")


def parse_args(argv: list[str] | None = None) -> tuple[argparse.Namespace, list[str]]:
    parser = argparse.ArgumentParser(
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        allow_abbrev=False,
    )
    sub = parser.add_subparsers(dest="command", required=True)
    common = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    common.add_argument("--run-dir", type=Path, required=True, help="the run directory")
    common.add_argument("--stage", required=True, help="the stage's folder name")
    common.add_argument(
        "--records", type=Path, default=RECORDS, help=f"the campaign folder (default {RECORDS})"
    )
    commits = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    commits.add_argument(
        "--commit", action="store_true", help="git-commit the stage folder and campaign.json"
    )
    sub.add_parser(
        "snapshot", parents=[common, commits], help="one slim checkpoint", allow_abbrev=False
    )
    watching = sub.add_parser(
        "watch", parents=[common, commits], help="snapshot periodically", allow_abbrev=False
    )
    watching.add_argument("--pid", type=int, required=True, help="the training process")
    watching.add_argument("--every-min", type=float, default=60.0, help="minutes between rounds")
    going = sub.add_parser(
        "continue",
        parents=[common, commits],
        help="restore if need be, then train",
        allow_abbrev=False,
    )
    going.add_argument(
        "--every-min", type=float, help="also watch the run, a snapshot every so many minutes"
    )
    going.add_argument("--into", help="the stage the watch snapshots into (default --stage)")
    args, rest = parser.parse_known_args(argv)
    if rest and args.command != "continue":
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    if args.command == "continue" and args.commit and not args.every_min:
        parser.error("continue --commit commits the watch's snapshots: give --every-min too")
    return args, rest


def run_snapshot(args: argparse.Namespace) -> int:
    cfg = SnapshotConfig(args.run_dir, args.records, args.stage)
    try:
        record = snapshot(cfg)
        line = f"{record.stage}: {record.env_steps} env steps, {record.updates} updates, "
        line += f"{record.episodes} episodes, {record.cpu_h:.2f} CPU h -> {cfg.stage_dir}"
        if args.commit:
            line += f", commit {commit(args.records, record)[:10]}"
    except (SnapshotError, subprocess.CalledProcessError) as exc:
        print(f"campaign.py: {getattr(exc, 'stderr', None) or exc}", file=sys.stderr)
        return 1
    print(line)
    return 0


def run_watch(args: argparse.Namespace) -> int:
    cfg = WatchConfig(
        SnapshotConfig(args.run_dir, args.records, args.stage),
        pid=args.pid,
        every_s=60.0 * args.every_min,
        commit=args.commit,
    )
    return 0 if watch(cfg, lambda line: print(f"campaign watch: {line}", flush=True)) else 1


def run_continue(args: argparse.Namespace, train_args: list[str]) -> int:
    run = RunPaths(args.run_dir)
    if current(run.root) is not None:
        print(f"{run.root} holds its own checkpoint: resuming that", file=sys.stderr)
    else:
        try:
            p = restore(args.records / args.stage, run.root)
        except FileNotFoundError as exc:
            print(f"campaign.py: {exc}", file=sys.stderr)
            return 2
        print(f"restored {args.stage}: {p.env_steps} env steps, {p.updates} updates", flush=True)
    config = load_config(run.config)
    if args.every_min:
        watcher = [sys.executable, str(SELF), "watch", "--run-dir", str(run.root)]
        watcher += ["--pid", str(os.getpid()), "--stage", args.into or args.stage]
        watcher += ["--records", str(args.records), "--every-min", str(args.every_min)]
        # Its own session: a Ctrl-C for the trainer leaves it to take the last snapshot.
        subprocess.Popen([*watcher, *(["--commit"] if args.commit else [])], start_new_session=True)
    train = [sys.executable, str(TRAIN), "--strategy", config.strategy, "--preset", config.preset]
    sys.stdout.flush()
    # The trainer takes over this process (and its pid, which the watch follows).
    os.execv(sys.executable, [*train, "--run-dir", str(run.root), *train_args])


def main(argv: list[str] | None = None) -> int:
    args, rest = parse_args(argv)
    if args.command == "snapshot":
        return run_snapshot(args)
    if args.command == "watch":
        return run_watch(args)
    return run_continue(args, rest)


if __name__ == "__main__":
    sys.exit(main())
