#pragma once
// Exact volumes of a sphere cut by axis-aligned planes, for coarse-graining
// grains onto slabs (z0 < z < z1) and transverse cells (y0 < y < y1, z0 < z < z1,
// any x). All lengths in the same unit [d]; volumes in that unit cubed.
//
// The slab volume is the spherical-segment formula. The cell volume is built by
// inclusion–exclusion from the closed-form volume of a sphere beyond two
// perpendicular planes (the integral of a circular-segment area, done by hand);
// its absolute error is a few ulps of r^3.

namespace chute::measure {

/// Volume of the part of a sphere of radius r (> 0) with z - zc < t:
/// 0 for t <= -r, the whole sphere for t >= r.
double sphere_below(double r, double t);

/// Volume of a sphere (centre height zc, radius r > 0) between the planes
/// z = z0 and z = z1 (z0 <= z1; either may be infinite).
double sphere_slab_volume(double r, double zc, double z0, double z1);

/// Volume of the part of a sphere of radius r centred at the origin with
/// y < a and z < b (a, b any reals, infinities allowed).
double sphere_below_corner(double r, double a, double b);

/// Volume of a sphere (centre yc, zc; radius r > 0) inside the cell
/// y0 < y < y1, z0 < z < z1 of infinite x extent (y0 <= y1, z0 <= z1; bounds may be infinite).
double sphere_cell_volume(double r, double yc, double zc, double y0, double y1, double z0,
                          double z1);

}  // namespace chute::measure
