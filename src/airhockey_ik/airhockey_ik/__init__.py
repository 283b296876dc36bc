"""Pinocchio kinematics, inverse-Jacobian IK, command guard and the IK node."""
