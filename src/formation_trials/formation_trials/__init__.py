"""What runs, records and studies trials: the runner, the recorder and the bag tools, analysis and figures."""
