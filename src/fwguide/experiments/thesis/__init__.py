"""The thesis's experiments and their extensions: Table 1, the feasibility map, the claims C1–C12, the
better convoy, the capture grid, the manoeuvres, geolocation error."""
