"""Experiments, by kind: `runs` (the run services of `fwguide run`, `compare`, `identify`,
`geolocate`), `thesis` (the thesis's experiments and their extensions), `batch` (sweeps) and
`report` (`reproduce`)."""
