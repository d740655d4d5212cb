"""What stands between the robots of a trial: the range-filtering radio relay, and the
lockstep clock of simulated trials."""
