// GoogleTest comparison of vectors, component by component.
#pragma once

#include <gtest/gtest.h>

#include "engine/core/math.h"

namespace haze::test {

inline void ExpectVecNear(const Vec3& a, const Vec3& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

}  // namespace haze::test
