# `colcon build` run in ros2_ws/ builds the packages under ../src.
build:
  base-paths: ["../src"]
  symlink-install: true
  cmake-args: ["-DBUILD_TESTING=OFF", "-DPython3_FIND_VIRTUALENV=ONLY"]
test:
  base-paths: ["../src"]
