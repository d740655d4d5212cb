"""Seeded studies of formation controllers: many centralized runs of one scenario over
factors and seeds, with success rates, intervals, figures and a report."""
