"""Reports: `fwguide reproduce` (every claim, verdict and evidence) and its HTML page."""
