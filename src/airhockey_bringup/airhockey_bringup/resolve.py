"""Turn a NodeSpec into a command line, the way `ros2 run PKG EXE --ros-args ...` does.

The executable is always looked up in the ament index first (`<prefix>/lib/<pkg>/<exe>`), so a
missing package or executable is reported before anything starts. Where the `ros2` CLI is on
PATH (a full ROS 2 install) the node is started through `ros2 run`; otherwise directly.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from airhockey_bringup.profiles import NodeSpec


class ResolveError(LookupError):
    """The package or executable of a node cannot be found; the message is one line."""


def find_executable(package: str, executable: str) -> Path:
    """`<prefix>/lib/<package>/<executable>` through the ament index, or ResolveError."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise ResolveError(
            f"package {package!r} not found in the ament index (is ros2_ws/env.sh sourced?)"
        ) from None
    except ValueError:
        raise ResolveError(f"{package!r} is not a valid ROS package name") from None
    path = prefix / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise ResolveError(f"package {package!r} has no executable {executable!r} (no {path})")
    return path


def ros_args(spec: NodeSpec, params_files: list[Path]) -> list[str]:
    """`--ros-args` remapping the node name and namespace and loading the parameter files."""
    args = ["--ros-args", "-r", f"__node:={spec.name}"]
    if spec.namespace:
        args += ["-r", f"__ns:={spec.namespace}"]
    for path in params_files:
        args += ["--params-file", str(path)]
    return args


def command_line(
    spec: NodeSpec, params_files: list[Path], use_ros2_cli: bool | None = None
) -> list[str]:
    """Full argv for `spec`; `use_ros2_cli=None` means: use `ros2 run` if it is on PATH."""
    extra = ros_args(spec, params_files)
    if spec.command:
        return [*spec.command, *extra]
    assert spec.package is not None and spec.executable is not None
    path = find_executable(spec.package, spec.executable)
    ros2 = shutil.which("ros2") if use_ros2_cli is not False else None
    if ros2:
        return [ros2, "run", spec.package, spec.executable, *extra]
    return [str(path), *extra]
