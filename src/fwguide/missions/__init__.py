"""Ground-station missions: QGroundControl `.plan` and `QGC WPL 110` files read (`files`), their
items turned into a route (`route`), and routes written back as `.plan` (`export`). The route's
geometry (legs, fillets, Dubins turns, loiters) is `fwguide.paths.route_plan`; docs/missions.md."""
