"""Plumbing every node of the project shares: parameters, QoS, the lifecycle base, the executor, the record codec and the names of topics and namespaces."""
