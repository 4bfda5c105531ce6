"""probe-testbed simulation: pybullet scenes, break-beam sensors, trials and campaigns."""
