#include "core/math.h"

namespace caustic {

Mat4 operator*(const Mat4& a, const Mat4& b) {
  Mat4 r;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a.at(i, k) * b.at(k, j);
      r.at(i, j) = s;
    }
  return r;
}

double determinant3(const Mat4& a) {
  return a.at(0, 0) * (a.at(1, 1) * a.at(2, 2) - a.at(1, 2) * a.at(2, 1)) -
         a.at(0, 1) * (a.at(1, 0) * a.at(2, 2) - a.at(1, 2) * a.at(2, 0)) +
         a.at(0, 2) * (a.at(1, 0) * a.at(2, 1) - a.at(1, 1) * a.at(2, 0));
}

Mat4 normal_matrix(const Mat4& a) {
  // Cofactor matrix of the 3x3 block equals det * inverse-transpose; the scale does not
  // matter for normals, which are renormalised, and the cofactors stay finite for any matrix.
  Mat4 r;
  auto c = [&](int i, int j) { return a.at(i, j); };
  r.at(0, 0) = c(1, 1) * c(2, 2) - c(1, 2) * c(2, 1);
  r.at(0, 1) = c(1, 2) * c(2, 0) - c(1, 0) * c(2, 2);
  r.at(0, 2) = c(1, 0) * c(2, 1) - c(1, 1) * c(2, 0);
  r.at(1, 0) = c(0, 2) * c(2, 1) - c(0, 1) * c(2, 2);
  r.at(1, 1) = c(0, 0) * c(2, 2) - c(0, 2) * c(2, 0);
  r.at(1, 2) = c(0, 1) * c(2, 0) - c(0, 0) * c(2, 1);
  r.at(2, 0) = c(0, 1) * c(1, 2) - c(0, 2) * c(1, 1);
  r.at(2, 1) = c(0, 2) * c(1, 0) - c(0, 0) * c(1, 2);
  r.at(2, 2) = c(0, 0) * c(1, 1) - c(0, 1) * c(1, 0);
  r.at(3, 3) = 1;
  return r;
}

Mat4 trs(const double t[3], const double q[4], const double sc[3]) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  struct {
    double x, y, z;
  } s{sc[0], sc[1], sc[2]};
  Mat4 r;
  r.at(0, 0) = (1 - 2 * (y * y + z * z)) * s.x;
  r.at(1, 0) = (2 * (x * y + z * w)) * s.x;
  r.at(2, 0) = (2 * (x * z - y * w)) * s.x;
  r.at(0, 1) = (2 * (x * y - z * w)) * s.y;
  r.at(1, 1) = (1 - 2 * (x * x + z * z)) * s.y;
  r.at(2, 1) = (2 * (y * z + x * w)) * s.y;
  r.at(0, 2) = (2 * (x * z + y * w)) * s.z;
  r.at(1, 2) = (2 * (y * z - x * w)) * s.z;
  r.at(2, 2) = (1 - 2 * (x * x + y * y)) * s.z;
  r.at(0, 3) = t[0];
  r.at(1, 3) = t[1];
  r.at(2, 3) = t[2];
  return r;
}

}  // namespace caustic
