"""Ship a two-step run's agents into the package: policy directories, model cards, results.

The shipped names are what `make_policy` and the policy node resolve: `balanced`, `aggressive`
and `defensive` (the ensemble members: step-2 balanced once step 2 has run, else the step-1
one) and `balanced_step1` (the step-1 balanced agent, kept for the self-play comparison).
Each shipped directory gets a MODEL_CARD.md written from the run's own records (config,
progress, episode log) and, when evaluated, its results against the baseline.
"""

from __future__ import annotations

import json
import os
import platform
from dataclasses import dataclass, replace
from pathlib import Path

import yaml
from airhockey_description.files import atomic_copy_tree, atomic_write_text
from airhockey_policy.agent.policy_files import META_FILE, WEIGHTS_FILE, read_policy_dir

from airhockey_training.config import STRATEGIES

CARD_FILE = "MODEL_CARD.md"
EVAL_FILE = "evaluation.json"


@dataclass(frozen=True)
class Member:
    """One agent to ship: its shipped name and the run that produced it."""

    name: str
    run_dir: Path
    step: int  # 1 or 2 of the two-step procedure
    snapshot: Path | None = None  # a saved policy of the run shipped instead of its last one

    @property
    def policy_dir(self) -> Path:
        return self.snapshot or self.run_dir / "policy"


def _has_policy(run_dir: Path) -> bool:
    """A policy and the records of a run that has checkpointed at least once."""
    files = (f"policy/{META_FILE}", f"policy/{WEIGHTS_FILE}", "progress.json", "config.yaml")
    return all((run_dir / f).is_file() for f in files)


def plan(root: Path, snapshots: dict[str, Path] | None = None) -> list[Member]:
    """The agents of a two-step root that can be shipped now (finished or not).

    `snapshots` maps a shipped name to a policy directory of the same run (e.g. one of its
    history/ snapshots, chosen on held-out seeds) to ship instead of the run's last policy; a
    member that shares the run (balanced_step1 before step 2) ships the same snapshot.
    """
    root = Path(root)
    members: list[Member] = []
    step2 = root / "step2" / "balanced"
    step1 = {s: root / "step1" / s for s in STRATEGIES}
    if _has_policy(step2):
        members.append(Member("balanced", step2, 2))
    elif _has_policy(step1["balanced"]):
        members.append(Member("balanced", step1["balanced"], 1))
    for strategy in ("aggressive", "defensive"):
        if _has_policy(step1[strategy]):
            members.append(Member(strategy, step1[strategy], 1))
    if _has_policy(step1["balanced"]):
        members.append(Member("balanced_step1", step1["balanced"], 1))
    return _with_snapshots(members, snapshots or {})


def _with_snapshots(members: list[Member], snapshots: dict[str, Path]) -> list[Member]:
    by_name = {m.name: m for m in members}
    unknown = sorted(set(snapshots) - set(by_name))
    if unknown:
        raise ValueError(f"no member named {unknown} to take a snapshot (have {sorted(by_name)})")
    chosen: dict[Path, Path] = {}  # run dir -> snapshot
    for name, snapshot in snapshots.items():
        member, snapshot = by_name[name], Path(snapshot)
        strategy = read_policy_dir(snapshot).strategy  # raises on a broken policy directory
        wanted = read_policy_dir(member.policy_dir).strategy
        if strategy != wanted:
            raise ValueError(
                f"snapshot {snapshot} is of strategy {strategy.name.lower()}, "
                f"{name} needs {wanted.name.lower()}"
            )
        run = Path(member.run_dir).resolve()
        if chosen.get(run, snapshot) != snapshot:
            raise ValueError(f"{name}: two different snapshots of one run {run}")
        chosen[run] = snapshot
    return [replace(m, snapshot=chosen.get(Path(m.run_dir).resolve())) for m in members]


def machine() -> str:
    """CPU model and core count of this machine, for the card."""
    model = platform.processor() or "unknown CPU"
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return f"{model}, {os.cpu_count()} cores, {platform.system()} {platform.machine()}"


def _episode_summary(run_dir: Path, upto: int | None, last: int = 100) -> str:
    from airhockey_training.curves import read_csv

    file = run_dir / "episodes.csv"
    if not file.is_file():
        return "no episode log"
    played = [r for r in read_csv(file) if upto is None or r.episode <= upto]
    own = [r for r in played if not r.opponent.endswith("[demo]")]
    if not own:
        return "no episodes of its own yet"
    tail = own[-last:]
    mean = sum(r.reward for r in tail) / len(tail)
    first = own[:last]
    start = sum(r.reward for r in first) / len(first)
    return (
        f"mean episodic reward {start:+.3f} over its first {len(first)} episodes, "
        f"{mean:+.3f} over its last {len(tail)} ({len(own)} episodes of its own)"
    )


def _cloning(config: dict) -> str:
    """How the run used the demonstrator (training/README.md: the cpu preset's departures)."""
    scale = config.get("dreamer", {}).get("bc_scale", 0.0)
    if not scale:
        return "off"
    labels = "DAgger labels on every step" if config.get("expert_labels") else "demo steps only"
    push, rule = config.get("demo_push", 0.0), config.get("demo_push_rule") or {}
    teacher = f", demo_push={push} (memoryless push labels for slow pucks)" if push else ""
    if push and rule:
        teacher += ", demo_push_rule " + ", ".join(f"{k}={v}" for k, v in sorted(rule.items()))
    return f"weight {scale}, {labels}, demo_action={config.get('demo_action')}{teacher}"


def model_card(member: Member, evaluation: dict | None, command: str | None) -> str:
    """Markdown card from the run's config.yaml, progress.json and episode log."""
    run = member.run_dir
    meta = json.loads((member.policy_dir / META_FILE).read_text())
    progress = json.loads((run / "progress.json").read_text())
    config = yaml.safe_load((run / "config.yaml").read_text())
    dreamer = meta.get("dreamer", {})
    keys = ("deter", "stoch", "classes", "units", "imag_horizon", "imag_last", "train_ratio")
    keys += ("batch_size", "batch_length", "lr")
    hyper = ", ".join(f"{k} {dreamer[k]}" for k in keys if k in dreamer)
    shipped = "the run's last policy"
    if member.snapshot is not None:
        shipped = f"the run's snapshot `{member.snapshot}` (not its last policy)"
    opponents = "baseline + self-play snapshots"
    if config.get("selfplay", {}).get("prefill"):
        opponents += f" + {len(config['selfplay']['prefill'])} step-1 checkpoints"
    lines = [
        f"# {member.name}",
        "",
        f"- strategy: {meta['strategy']} (two-step procedure, step {member.step})",
        f"- DreamerV3 {meta.get('dreamer_size', '?')}: {hyper}",
        f"- preset: {config.get('preset')}; workers {config.get('workers')}; "
        f"demonstration steps {config.get('demo_steps', 0)}; opponents: {opponents}",
        f"- behaviour cloning: {_cloning(config)}",
        f"- trained for {meta.get('env_steps', '?')} env steps, {meta.get('updates', '?')} "
        f"updates, {meta.get('episodes', '?')} episodes (run at its last checkpoint: "
        f"{progress['env_steps']} env steps, {progress['wall_s'] / 3600:.2f} h of training "
        "wall time)",
        f"- shipped policy: {shipped}",
        f"- machine: {machine()}",
        f"- learning: {_episode_summary(run, meta.get('episodes') if member.snapshot else None)}",
        f"- source run: `{run}` (full config in its config.yaml)",
    ]
    if evaluation is not None:
        lines += ["", "## Evaluation", "", results_table([(member.name, evaluation)])]
        if command:
            lines += ["", f"Measured with `{command}`."]
    return "\n".join(lines) + "\n"


def results_table(rows: list[tuple[str, dict]]) -> str:
    """Markdown table of evaluate.py summaries (left = the agent, right = its opponent)."""
    head = (
        "| agent | opponent | matches | W / D / L | score per match | goals per match | "
        "faults per match | penalty max | inference p99 ms |\n|---|---|---|---|---|---|---|---|---|"
    )
    out = [head]
    for name, s in rows:
        left, right = s["left"], s["right"]
        out.append(
            f"| {name} | {right['agent']} | {s['matches']} | {left['wins']} / {s['draws']} / "
            f"{right['wins']} | {left['score_per_match']:.2f} : {right['score_per_match']:.2f} | "
            f"{left['goals_per_match']:.2f} : {right['goals_per_match']:.2f} | "
            f"{left['faults_per_match']:.2f} : {right['faults_per_match']:.2f} | "
            f"{left['penalty_points_max']:.1f} | {left['inference_ms_p99']:.2f} |"
        )
    return "\n".join(out)


def ship(member: Member, dest: Path) -> Path:
    """Copy the member's policy to dest/<name>/ (atomically) with its card, not yet evaluated."""
    target = Path(dest) / member.name
    atomic_copy_tree(member.policy_dir, target)
    atomic_write_text(target / CARD_FILE, model_card(member, None, None))
    return target


def record_evaluation(member: Member, target: Path, evaluation: dict, command: str) -> None:
    """Add the shipped agent's evaluation: evaluation.json and the card's results table."""
    atomic_write_text(target / EVAL_FILE, json.dumps(evaluation, indent=1))
    atomic_write_text(target / CARD_FILE, model_card(member, evaluation, command))
