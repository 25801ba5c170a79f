"""The world and the vehicle: pure data and physics, no planning.

SI units throughout: metres, seconds, m/s, radians. Local metric frame: x east,
y north, z depth (positive down). Headings are math angles from +x,
counter-clockwise.
"""
