// Exact sphere–slab and sphere–cell volumes (measure/geometry.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "chute/measure/geometry.hpp"

namespace {

using namespace chute::measure;
constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

double ball(double r) { return 4.0 / 3.0 * kPi * r * r * r; }
// spherical cap of height h: pi h^2 (3r - h) / 3
double cap(double r, double h) { return kPi * h * h * (3.0 * r - h) / 3.0; }

TEST(MeasureGeometry, SlabCutThroughSphereGivesAnalyticCapVolume) {
  const double r = 0.55, zc = 2.0;
  for (double h : {0.0, 1e-6, 0.01, 0.2, 0.55, 0.8, 1.1}) {
    // the slab holds the top cap of height h
    EXPECT_NEAR(sphere_slab_volume(r, zc, zc + r - h, zc + 5.0), cap(r, h), 1e-15) << "h = " << h;
    // and the bottom cap of the same height
    EXPECT_NEAR(sphere_slab_volume(r, zc, -kInf, zc - r + h), cap(r, h), 1e-15) << "h = " << h;
  }
  // a slab through the middle holds the sphere minus two caps
  EXPECT_NEAR(sphere_slab_volume(r, zc, zc - 0.1, zc + 0.3), ball(r) - cap(r, r - 0.1) - cap(r, r - 0.3), 1e-15);
  EXPECT_DOUBLE_EQ(sphere_slab_volume(r, zc, zc - 1, zc + 1), ball(r));
  EXPECT_NEAR(sphere_slab_volume(r, zc, zc + r, zc + 2), 0.0, 1e-15);
}

TEST(MeasureGeometry, ThinSlabsTileTheSphere) {
  const double r = 0.47, zc = 0.3137;
  double sum = 0;
  for (int k = -10; k < 10; ++k) sum += sphere_slab_volume(r, zc, 0.1 * k, 0.1 * (k + 1));
  EXPECT_NEAR(sum, ball(r), 1e-14);
}

TEST(MeasureGeometry, CellVolumeMatchesIndependentQuadrature) {
  // reference values: adaptive quadrature at 25 digits (mpmath) of the disk-strip area
  // over z, an integral independent of the closed form used by the code
  struct Case { double r, yc, zc, y0, y1, z0, z1, volume; };
  const Case cases[] = {
      {0.5, 0.1, 0.2, 0.0, 1.0, 0.0, 1.0, 0.26331204327356779303},
      {0.6, 0.0, 0.0, -0.3, 0.25, -0.1, 0.4, 0.29525653444614147822},
      {0.45, 2.3, -1.1, 2.0, 2.5, -1.5, -1.0, 0.17914179204022273413},
      {0.5, 0.0, 0.0, 0.49, 0.6, -0.05, 0.05, 0.00011687521348804965705},
      {0.55, 0.0, 0.0, -0.02, 0.03, -0.6, 0.6, 0.047479936971253748827},
      {0.4, 0.37, 0.0, 0.0, 0.1, 0.2, 0.3, 0.00095931843294403270392},
  };
  for (const Case& c : cases) {
    const double v = sphere_cell_volume(c.r, c.yc, c.zc, c.y0, c.y1, c.z0, c.z1);
    EXPECT_NEAR(v, c.volume, 1e-10 * c.volume + 1e-15) << "r " << c.r << " cell y " << c.y0 << ".." << c.y1;
  }
}

TEST(MeasureGeometry, CellsOfAnyGridTileTheSlab) {
  const double r = 0.58, yc = -0.123, zc = 0.77;
  for (double dy : {0.1, 0.37, 1.0}) {
    for (double dz : {0.05, 0.3, 1.0}) {
      double total = 0;
      for (int k = -30; k < 30; ++k) {
        double row = 0;
        for (int j = -30; j < 30; ++j)
          row += sphere_cell_volume(r, yc, zc, j * dy, (j + 1) * dy, k * dz, (k + 1) * dz);
        EXPECT_NEAR(row, sphere_slab_volume(r, zc, k * dz, (k + 1) * dz), 1e-14) << dy << " " << dz << " " << k;
        total += row;
      }
      EXPECT_NEAR(total, ball(r), 1e-13);
    }
  }
}

TEST(MeasureGeometry, PlanesThroughTheCentreCutQuartersAndHalves) {
  const double r = 0.5;
  EXPECT_NEAR(sphere_cell_volume(r, 1, 2, 1, kInf, 2, kInf), ball(r) / 4, 1e-15);
  EXPECT_NEAR(sphere_cell_volume(r, 1, 2, -kInf, 1, 2, kInf), ball(r) / 4, 1e-15);
  EXPECT_NEAR(sphere_cell_volume(r, 1, 2, -kInf, 1, -kInf, kInf), ball(r) / 2, 1e-15);
  // a cell that contains the whole sphere, and one that misses it
  EXPECT_NEAR(sphere_cell_volume(r, 1, 2, 0, 2, 1, 3), ball(r), 1e-15);
  EXPECT_EQ(sphere_cell_volume(r, 1, 2, 1.6, 3, 1, 3), 0.0);
  // mirror symmetry in y and in z
  const double a = sphere_cell_volume(r, 0, 0, 0.1, 0.3, -0.2, 0.05);
  EXPECT_NEAR(sphere_cell_volume(r, 0, 0, -0.3, -0.1, -0.2, 0.05), a, 1e-15);
  EXPECT_NEAR(sphere_cell_volume(r, 0, 0, 0.1, 0.3, -0.05, 0.2), a, 1e-15);
}

}  // namespace
