"""Run services: what `fwguide run`, `compare`, `identify` and `geolocate` do for one scenario or file."""
