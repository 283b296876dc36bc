"""Launch profiles: YAML files listing the nodes to start, in order, with their parameters.

A profile file (``config/<name>.yaml``)::

    description: one line shown by --help
    nodes:
      - name: ik_node                 # ROS node name (passed as __node)
        package: airhockey_ik         # with `executable`: resolved as `ros2 run` does
        executable: ik_node
        per_arm: true                 # one instance per arm, in namespace /<arm>
        params: {arm: "{arm}"}        # inline ROS parameters ("{arm}" is substituted)
        params_files: [ik.yaml]       # ROS parameter files, relative to the profile's folder
        ready_topic: "/{arm}/joint_command"  # start the next node once this has a publisher
        ready_timeout: 30.0
        on_exit: fail                 # its clean exit (code 0): fail | shutdown (ends the run)
      - name: probe
        command: ["{python}", "node.py"]   # escape hatch instead of package/executable

Everything is checked on load, so a typo stops the launcher before any node starts.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from airhockey_bringup.interfaces import ARMS

CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"
_NODE_KEYS = {
    "name",
    "package",
    "executable",
    "command",
    "per_arm",
    "params",
    "params_files",
    "ready_topic",
    "ready_timeout",
    "on_exit",
}
ON_EXIT = ("fail", "shutdown")


class ProfileError(ValueError):
    """A profile or parameter file is unusable; the message is one line for the user."""


@dataclass(frozen=True)
class NodeSpec:
    """One node process to start (already expanded per arm)."""

    name: str
    namespace: str = ""  # "" or "/left", "/right"
    package: str | None = None
    executable: str | None = None
    command: tuple[str, ...] = ()
    params: dict[str, Any] = field(default_factory=dict)
    params_files: tuple[Path, ...] = ()
    ready_topic: str | None = None
    ready_timeout: float = 30.0
    on_exit: str = "fail"

    @property
    def label(self) -> str:
        """Unique label, e.g. "left/ik_node"; also the stem of the node's log file."""
        return f"{self.namespace.strip('/')}/{self.name}" if self.namespace else self.name


@dataclass(frozen=True)
class Profile:
    name: str
    description: str
    nodes: tuple[NodeSpec, ...]
    path: Path


def default_config_dir() -> Path:
    """The source config/ folder (symlink or develop install), else the installed share copy."""
    if CONFIG_DIR.is_dir():
        return CONFIG_DIR
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("airhockey_bringup")) / "config"


def available_profiles(config_dir: Path) -> dict[str, Path]:
    return {p.stem: p for p in sorted(config_dir.glob("*.yaml"))}


def _substitute(value: Any, mapping: dict[str, str]) -> Any:
    if isinstance(value, str):
        for key, repl in mapping.items():
            value = value.replace("{" + key + "}", repl)
        return value
    if isinstance(value, list):
        return [_substitute(v, mapping) for v in value]
    if isinstance(value, dict):
        return {k: _substitute(v, mapping) for k, v in value.items()}
    return value


def load_yaml(path: Path, what: str) -> Any:
    try:
        text = path.read_text()
    except OSError as exc:
        raise ProfileError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ProfileError(f"{what} {path} is not valid YAML{where}") from None


def check_params_file(path: Path) -> None:
    """A ROS 2 parameter file: {node_name_or_/**: {ros__parameters: {name: value}}}."""
    data = load_yaml(path, "parameter file")
    if not isinstance(data, dict) or not data:
        raise ProfileError(f"bad parameter file {path}: expected a mapping of node names")
    for node, body in data.items():
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict):
            raise ProfileError(
                f"bad parameter file {path}: entry {node!r} needs a 'ros__parameters' mapping"
            )


def _node_specs(raw: Any, index: int, base: Path, arms: tuple[str, ...]) -> list[NodeSpec]:
    where = f"profile {base.name}: node #{index + 1}"
    if not isinstance(raw, dict):
        raise ProfileError(f"{where} must be a mapping")
    unknown = set(raw) - _NODE_KEYS
    if unknown:
        raise ProfileError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
    name = raw.get("name")
    if not isinstance(name, str) or not name.isidentifier():
        raise ProfileError(f"{where}: 'name' must be a ROS node name, got {name!r}")
    has_exe = "package" in raw or "executable" in raw
    if has_exe == ("command" in raw):
        raise ProfileError(f"{where} ({name}): give either package+executable or command")
    if has_exe and not (
        isinstance(raw.get("package"), str) and isinstance(raw.get("executable"), str)
    ):
        raise ProfileError(f"{where} ({name}): 'package' and 'executable' must both be strings")
    command = raw.get("command", [])
    if not isinstance(command, list) or not all(isinstance(c, str) for c in command):
        raise ProfileError(f"{where} ({name}): 'command' must be a list of strings")
    if has_exe is False and not command:
        raise ProfileError(f"{where} ({name}): 'command' is empty")
    params = raw.get("params", {})
    if not isinstance(params, dict):
        raise ProfileError(f"{where} ({name}): 'params' must be a mapping")
    files = raw.get("params_files", [])
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        raise ProfileError(f"{where} ({name}): 'params_files' must be a list of paths")
    timeout = raw.get("ready_timeout", 30.0)
    if not isinstance(timeout, int | float) or not timeout > 0:
        raise ProfileError(f"{where} ({name}): 'ready_timeout' must be a positive number")
    ready = raw.get("ready_topic")
    if ready is not None and not isinstance(ready, str):
        raise ProfileError(f"{where} ({name}): 'ready_topic' must be a topic name")

    on_exit = raw.get("on_exit", "fail")
    if on_exit not in ON_EXIT:
        raise ProfileError(f"{where} ({name}): 'on_exit' must be one of {', '.join(ON_EXIT)}")

    specs = []
    for arm in arms if raw.get("per_arm", False) else (None,):
        mapping = {"python": sys.executable, "config_dir": str(base.parent)}
        if arm is not None:
            mapping["arm"] = arm
        paths = tuple((base.parent / _substitute(f, mapping)).resolve() for f in files)
        for path in paths:
            check_params_file(path)
        specs.append(
            NodeSpec(
                name=name,
                namespace=f"/{arm}" if arm else "",
                package=raw.get("package"),
                executable=raw.get("executable"),
                command=tuple(_substitute(command, mapping)),
                params=_substitute(params, mapping),
                params_files=paths,
                ready_topic=_substitute(ready, mapping) if ready else None,
                ready_timeout=float(timeout),
                on_exit=on_exit,
            )
        )
    return specs


def load_profile(name: str, config_dir: Path, arms: tuple[str, ...] = ARMS) -> Profile:
    """Load and check profile `name` from `config_dir`, expanding per-arm nodes for `arms`."""
    profiles = available_profiles(config_dir)
    if name not in profiles:
        known = ", ".join(profiles) or "none"
        raise ProfileError(f"unknown profile {name!r} (known: {known})")
    for arm in arms:
        if arm not in ARMS:
            raise ProfileError(f"unknown arm {arm!r} (known: {', '.join(ARMS)})")
    path = profiles[name]
    data = load_yaml(path, "profile")
    if not isinstance(data, dict) or not isinstance(data.get("nodes"), list) or not data["nodes"]:
        raise ProfileError(f"profile {path} needs a non-empty 'nodes' list")
    nodes = [
        spec for i, raw in enumerate(data["nodes"]) for spec in _node_specs(raw, i, path, arms)
    ]
    labels = [n.label for n in nodes]
    duplicates = sorted({x for x in labels if labels.count(x) > 1})
    if duplicates:
        raise ProfileError(f"profile {path}: duplicate node(s) {', '.join(duplicates)}")
    return Profile(
        name=name,
        description=str(data.get("description", "")).strip(),
        nodes=tuple(nodes),
        path=path,
    )
