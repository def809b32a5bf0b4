"""The robot pcnav simulates (its URDF), installed with pcnav as pcnav.robots."""
