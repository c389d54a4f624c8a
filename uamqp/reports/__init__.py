"""Results folders, reports and figures of runs (matplotlib, Agg backend)."""
