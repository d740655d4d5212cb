"""What runs, records and compares trials: the runner, the lifecycle manager, the trial recorder, analysis and figures."""
