"""probe-testbed gymnasium environments for sensor-placement agents."""
