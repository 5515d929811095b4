// Small 3-vector used for particle positions, velocities and forces. 2-D runs keep z = 0 throughout, so the
// same code serves both dimensions without branching in the hot loops.
#pragma once
#include <cmath>

namespace snowsph {

struct Vec3 {
  double x = 0, y = 0, z = 0;

  constexpr double& operator[](int a) { return a == 0 ? x : (a == 1 ? y : z); }
  constexpr double operator[](int a) const { return a == 0 ? x : (a == 1 ? y : z); }
  constexpr Vec3& operator+=(const Vec3& o) { x += o.x; y += o.y; z += o.z; return *this; }
  constexpr Vec3& operator-=(const Vec3& o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
  constexpr Vec3& operator*=(double s) { x *= s; y *= s; z *= s; return *this; }
};

constexpr Vec3 operator+(Vec3 a, const Vec3& b) { return a += b; }
constexpr Vec3 operator-(Vec3 a, const Vec3& b) { return a -= b; }
constexpr Vec3 operator-(const Vec3& a) { return {-a.x, -a.y, -a.z}; }
constexpr Vec3 operator*(Vec3 a, double s) { return a *= s; }
constexpr Vec3 operator*(double s, Vec3 a) { return a *= s; }
constexpr double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
inline bool isfinite(const Vec3& a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

// A 3-vector on 32 bytes of its own, so that one 256-bit load reads it whole: the implicit solve's vectors
// that its product reads through the neighbour list. The 4th double is 0, or a scalar loaded with the vector
// (the solve's assembly keeps mu_j there: partner_loads.hpp).
struct alignas(32) Vec3Padded {
  Vec3 v;
  double pad = 0;
};

// Symmetric 3x3 tensor (strain rate, stress): xx, yy, zz, xy, xz, yz.
struct Sym3 {
  double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;
  // (T n) for a vector n.
  constexpr Vec3 apply(const Vec3& n) const {
    return {xx * n.x + xy * n.y + xz * n.z, xy * n.x + yy * n.y + yz * n.z, xz * n.x + yz * n.y + zz * n.z};
  }
  constexpr Sym3 scaled(double s) const { return {xx * s, yy * s, zz * s, xy * s, xz * s, yz * s}; }
  constexpr double trace() const { return xx + yy + zz; }
  // T:T = sum_ab T_ab T_ab.
  constexpr double contract() const {
    return xx * xx + yy * yy + zz * zz + 2.0 * (xy * xy + xz * xz + yz * yz);
  }
};

}  // namespace snowsph
