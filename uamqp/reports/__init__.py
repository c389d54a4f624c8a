"""Report figures (matplotlib, Agg backend): strobe snapshots, time series, comparisons."""

from uamqp.reports.plots import plot_comparison, plot_step_times, plot_strobe, plot_time_series

__all__ = ["plot_comparison", "plot_step_times", "plot_strobe", "plot_time_series"]
