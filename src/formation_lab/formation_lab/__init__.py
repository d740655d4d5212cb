"""The ROS-free laboratory the runner, the studies and the benchmarks share: the scenario
schema and the shipped scenarios, the centralized simulation, the trace, metrics and
samples."""
