"""fwguide — guidance (outer-loop) laws for fixed-wing UAVs.

Layers, lowest first (a module imports only from layers below it):
frames & wind → plants → paths → guidance → sim (engine, metrics, results) → scenario → cli.
"""

__version__ = "0.2.0"
