"""Tracking a moving ground target: loiter (THESIS §8), convoy (§9), mode choice (§10), capture and
the guard (docs/tracking.md). Modules: loiter, weave, convoy, rendezvous, capture, intercept, modes,
camera_loop."""
