"""The benchmark: the thesis's Table 1 experiment and a full-domain case on any GPU."""

from .measure import CASES, THESIS_TABLE1, VARIANTS, copy_bandwidth, measure, run

__all__ = ["CASES", "THESIS_TABLE1", "VARIANTS", "copy_bandwidth", "measure", "run"]
