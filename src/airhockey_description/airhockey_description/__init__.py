"""Single source of truth: table geometry, limits table, frames and the MJCF robot/table description shared by MuJoCo and Pinocchio."""
