// Signed distance fields: exact distances and analytic gradients for every primitive.
#include <drape/sdf.hpp>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cstring>
#include <random>

using namespace drape;

namespace {

std::vector<std::pair<std::string, Shape>> all_shapes() {
  Transform moved;
  moved.translation = Vec3(0.1f, -0.2f, 0.3f);
  moved.rotation = axis_angle_degrees(Vec3(1, 2, 3), 37.0f);
  moved.scale = 1.5f;
  Shape pair{Union{{Shape{Sphere{0.2f}, {}}, Shape{Box{Vec3(0.1f, 0.3f, 0.2f)}, moved}}}, {}};
  return {
      {"plane", Shape{Plane{Vec3(0.6f, 0.8f, 0.0f), 0.1f}, {}}},
      {"sphere", Shape{Sphere{0.25f}, moved}},
      {"box", Shape{Box{Vec3(0.3f, 0.05f, 0.2f)}, moved}},
      {"rounded_box", Shape{RoundedBox{Vec3(0.3f, 0.15f, 0.2f), 0.05f}, moved}},
      {"capsule", Shape{Capsule{0.1f, 0.2f}, moved}},
      {"cylinder", Shape{Cylinder{0.2f, 0.15f}, moved}},
      {"torus", Shape{Torus{0.3f, 0.08f}, moved}},
      {"union", pair},
  };
}

}  // namespace

namespace {
template <class P>
float phi_of(const P& primitive, const Vec3& x, const Transform& transform = {}) {
  return Shape{primitive, transform}.phi(x);
}
}  // namespace

TEST(Sdf, KnownValues) {
  EXPECT_FLOAT_EQ(phi_of(Sphere{0.25f}, Vec3(0, 1, 0)), 0.75f);
  EXPECT_FLOAT_EQ(phi_of(Sphere{0.25f}, Vec3(0, 0, 0)), -0.25f);
  EXPECT_FLOAT_EQ(phi_of(Box{Vec3(1, 1, 1)}, Vec3(2, 2, 1)), std::sqrt(2.0f));
  EXPECT_FLOAT_EQ(phi_of(Box{Vec3(1, 2, 3)}, Vec3(0.5f, 0, 0)), -0.5f);
  EXPECT_FLOAT_EQ(phi_of(RoundedBox{Vec3(1, 1, 1), 0.25f}, Vec3(2, 2, 0)), std::sqrt(2.0f) * 1.25f - 0.25f);
  EXPECT_FLOAT_EQ(phi_of(Torus{0.3f, 0.1f}, Vec3(0.3f, 0, 0)), -0.1f);
  EXPECT_FLOAT_EQ(phi_of(Torus{0.3f, 0.1f}, Vec3(0, 0.5f, 0)), std::sqrt(0.34f) - 0.1f);
  EXPECT_FLOAT_EQ(phi_of(Capsule{0.1f, 0.2f}, Vec3(0, 0.5f, 0)), 0.2f);
  EXPECT_FLOAT_EQ(phi_of(Cylinder{0.2f, 0.1f}, Vec3(0.5f, 0.3f, 0)), std::hypot(0.3f, 0.2f));
  Transform scaled;
  scaled.scale = 2.0f;
  scaled.translation = Vec3(1, 0, 0);
  EXPECT_FLOAT_EQ(phi_of(Sphere{0.25f}, Vec3(1, 1, 0), scaled), 0.5f);
}

// For an exact SDF, stepping back along the gradient by phi lands on the surface, and phi is
// 1-Lipschitz. Together they pin the distance down; a bound-only SDF fails the first.
TEST(Sdf, ExactDistanceAndUnitGradientEverywhere) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-0.8f, 0.8f);
  for (const auto& [name, shape] : all_shapes()) {
    SCOPED_TRACE(name);
    for (int k = 0; k < 2000; ++k) {
      const Vec3 x(u(rng), u(rng), u(rng));
      const SdfSample s = shape.sample(x);
      ASSERT_NEAR(s.grad.norm(), 1.0f, 1e-4f);
      // A union is exact outside; inside overlapping children the min bounds the depth.
      if (name == "union" && s.phi < 0.0f) continue;
      const Vec3 surface = x - s.phi * s.grad;
      ASSERT_NEAR(shape.phi(surface), 0.0f, 2e-5f) << "x = " << x.transpose() << " phi " << s.phi;
      const Vec3 y(u(rng), u(rng), u(rng));
      ASSERT_LE(std::abs(shape.phi(y) - s.phi), (y - x).norm() + 1e-5f);
    }
  }
}

TEST(Sdf, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-0.8f, 0.8f);
  const float h = 1e-3f;
  for (const auto& [name, shape] : all_shapes()) {
    SCOPED_TRACE(name);
    int checked = 0;
    for (int k = 0; k < 2000 && checked < 300; ++k) {
      const Vec3 x(u(rng), u(rng), u(rng));
      Vec3 fd;
      for (int a = 0; a < 3; ++a) {
        const Vec3 e = Vec3::Unit(a) * h;
        fd[a] = (shape.phi(x + e) - shape.phi(x - e)) / (2 * h);
      }
      // Skip the medial axis (inside boxes, on ridges) where phi has a kink and no gradient.
      if (std::abs(fd.norm() - 1.0f) > 1e-2f) continue;
      ++checked;
      ASSERT_LT((fd - shape.sample(x).grad).norm(), 2e-2f) << "x = " << x.transpose();
    }
    EXPECT_GT(checked, 100);
  }
}

TEST(Sdf, SolidsTakeTheMinimum) {
  std::vector<Solid> solids{{"ground", Shape{Plane{}, {}}, 0.0f}, {"ball", Shape{Sphere{0.25f}, {}}, 0.5f}};
  EXPECT_FLOAT_EQ(sample_solids(solids, Vec3(0, 0.3f, 0)).phi, 0.05f);
  EXPECT_FLOAT_EQ(sample_solids(solids, Vec3(2, 0.1f, 0)).phi, 0.1f);
}

// nearest_solids samples spheres four points at a time (src/core/sphere_field.hpp), the other
// solids one at a time: every point's sample and solid must be nearest_solid's to the bit, on
// any number of threads, for points at the centre, on the surface, far off and not finite.
TEST(Sdf, NearestSolidsIsNearestSolidToTheBit) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  Transform moved;
  moved.translation = Vec3(0.1f, -0.2f, 0.05f);
  moved.rotation = axis_angle_degrees(Vec3(1, 2, 3), 37.0f);
  moved.scale = 1.7f;
  const std::vector<std::vector<Solid>> scenes = {
      {{"ball", Shape{Sphere{0.25f}, moved}, 0.5f}},
      {{"ground", Shape{Plane{}, {}}, 0.0f}, {"ball", Shape{Sphere{0.25f}, {}}, 0.5f},
       {"box", Shape{Box{Vec3(0.3f, 0.05f, 0.2f)}, moved}, 0.1f}}};
  std::vector<Vec3> points(5003);  // not a multiple of four: the last ones one at a time
  for (Vec3& x : points) x = Vec3(u(rng), u(rng), u(rng));
  points[7] = moved.translation;  // the centre, where the gradient falls back to +y
  points[8] = Vec3::Zero();
  points[9] = Vec3(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f);
  points[10] = Vec3(std::numeric_limits<float>::infinity(), 0.0f, 0.0f);
  for (const std::vector<Solid>& solids : scenes) {
    for (const int threads : {1, 2}) {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
      std::vector<SolidSample> all(points.size());
      nearest_solids(solids, points, all);
      for (std::size_t i = 0; i < points.size(); ++i) {
        const SolidSample one = nearest_solid(solids, points[i]);
        ASSERT_EQ(all[i].solid, one.solid) << solids.size() << " solids, point " << i;
        ASSERT_EQ(std::memcmp(&all[i].sdf, &one.sdf, sizeof(SdfSample)), 0) << solids.size() << " solids, point " << i;
      }
    }
  }
}
