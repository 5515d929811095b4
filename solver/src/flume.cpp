#include "snowsph/flume.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace snowsph {

FlumeProfile::FlumeProfile(double slope_angle_deg, double slope_length, double runout_length, double fillet_radius)
    : theta_(slope_angle_deg * std::numbers::pi / 180.0), Ls_(slope_length), Lr_(runout_length), R_(fillet_radius) {
  cos_ = std::cos(theta_);
  sin_ = std::sin(theta_);
  tan_ = std::tan(theta_);
  // The fillet is tangent to both panels; its tangent points lie d = R tan(theta/2) from the corner.
  d_ = R_ * std::tan(0.5 * theta_);
  xc_ = Ls_ * cos_;
  ztop_ = Ls_ * sin_;
  xend_ = xc_ + Lr_;
  xt1_ = xc_ - d_ * cos_;
  zt1_ = d_ * sin_;
  xt2_ = xc_ + d_;
  s_t1_ = Ls_ - d_;
  s_t2_ = s_t1_ + R_ * theta_;
  s_end_ = s_t2_ + (Lr_ - d_);
}

Vec3 FlumeProfile::point(double s) const {
  if (s <= s_t1_) return {s * cos_, 0, ztop_ - s * sin_};
  if (s >= s_t2_) return {xt2_ + (s - s_t2_), 0, 0};
  // On the arc, centre O = (xt2, R); beta is the angle of the normal from the vertical.
  const double beta = theta_ - (s - s_t1_) / R_;
  return {xt2_ - R_ * std::sin(beta), 0, R_ - R_ * std::cos(beta)};
}

Vec3 FlumeProfile::normal(double s) const {
  if (s <= s_t1_) return {sin_, 0, cos_};
  if (s >= s_t2_) return {0, 0, 1};
  const double beta = theta_ - (s - s_t1_) / R_;
  return {std::sin(beta), 0, std::cos(beta)};
}

double FlumeProfile::surface_z(double x) const {
  if (x <= xt1_) return ztop_ - x * tan_;
  if (x >= xt2_) return 0.0;
  const double u = xt2_ - x;
  return R_ - std::sqrt(std::max(0.0, R_ * R_ - u * u));
}

double FlumeProfile::cos_slope(double x) const {
  if (x <= xt1_) return cos_;
  if (x >= xt2_) return 1.0;
  const double u = (xt2_ - x) / R_;
  return std::sqrt(std::max(0.0, 1.0 - u * u));
}

FlumeProfile::Projection FlumeProfile::project(double x, double z) const {
  // Nearest point on each of the three pieces (each clamped to its own extent), then the closest of them.
  const double c = cos_, sn = sin_;
  Projection best{0, 0};
  double best_d2 = std::numeric_limits<double>::infinity();
  auto consider = [&](double s, const Vec3& q, const Vec3& n) {
    const double dxq = x - q.x, dzq = z - q.z;
    const double d2 = dxq * dxq + dzq * dzq;
    if (d2 < best_d2) {
      best_d2 = d2;
      const double h = std::sqrt(d2);
      best = {s, (dxq * n.x + dzq * n.z) >= 0 ? h : -h};
    }
  };
  // Slope line from the top edge (extends upslope without limit).
  const double s1 = std::min(x * c - (z - ztop_) * sn, s_t1_);
  consider(s1, point(s1), normal(s1));
  // Floor (extends beyond the far edge without limit).
  const double s3 = s_t2_ + std::max(0.0, x - xt2_);
  consider(s3, point(s3), normal(s3));
  if (R_ > 0) {
    const double wx = x - xt2_, wz = z - R_;
    const double beta = std::clamp(std::atan2(-wx, -wz), 0.0, theta_);
    const double s2 = s_t1_ + R_ * (theta_ - beta);
    consider(s2, point(s2), normal(s2));
  }
  return best;
}

std::array<Vec3, 2> Flume::release_box() const {
  const double x0 = release_upslope_edge, x1 = x0 + release_size.x;
  const double zb = profile.surface_z(0.5 * (x0 + x1)) + release_height;
  return {Vec3{x0, -0.5 * release_size.y, zb}, Vec3{x1, 0.5 * release_size.y, zb + release_size.z}};
}

std::vector<Stake> Flume::stakes() const {
  std::vector<Stake> out;
  if (obstacle.type != ObstacleType::Stakes) return out;
  const Obstacle& o = obstacle;
  const double r = 0.5 * o.stake_diameter, pitch = o.stake_diameter + o.clear_spacing;
  const int n = std::max(1, static_cast<int>(std::floor((o.lateral_extent - o.stake_diameter) / pitch + 1e-9)) + 1);
  for (int row = 0; row < o.stake_rows; ++row) {
    const double x = profile.corner_x() + o.position + r + row * o.row_spacing;
    // Odd rows sit in the gaps of the even ones (staggered), one stake fewer.
    const bool odd = row % 2 == 1;
    const int m = odd ? n - 1 : n;
    for (int k = 0; k < m; ++k) out.push_back({x, (k - 0.5 * (m - 1)) * pitch, r, o.stake_height});
  }
  return out;
}

std::vector<std::array<Vec3, 2>> Flume::wall_boxes() const {
  std::vector<std::array<Vec3, 2>> out;
  if (obstacle.type != ObstacleType::NotchedWall) return out;
  const Obstacle& o = obstacle;
  const double x0 = profile.corner_x() + o.position, x1 = x0 + o.wall_thickness;
  const double e = 0.5 * o.lateral_extent, nw = 0.5 * o.notch_width, H = o.wall_height;
  out.push_back({Vec3{x0, -e, 0}, Vec3{x1, -nw, H}});
  out.push_back({Vec3{x0, nw, 0}, Vec3{x1, e, H}});
  if (o.notch_depth < H) out.push_back({Vec3{x0, -nw, 0}, Vec3{x1, nw, H - o.notch_depth}});
  return out;
}

std::optional<double> Flume::obstacle_x() const {
  if (obstacle.type == ObstacleType::None) return std::nullopt;
  return profile.corner_x() + obstacle.position;
}

std::optional<double> Flume::narrowest_gap() const {
  if (obstacle.type == ObstacleType::Stakes) {
    // Between staggered rows the diagonal gap may be the narrowest.
    const double pitch = obstacle.stake_diameter + obstacle.clear_spacing;
    double gap = obstacle.clear_spacing;
    if (obstacle.stake_rows > 1)
      gap = std::min(gap, std::hypot(obstacle.row_spacing, 0.5 * pitch) - obstacle.stake_diameter);
    return gap;
  }
  if (obstacle.type == ObstacleType::NotchedWall) return obstacle.notch_width;
  return std::nullopt;
}

std::vector<std::array<double, 2>> Flume::outline() const {
  const double w = 0.5 * width, xe = profile.end_x();
  return {{0, -w}, {xe, -w}, {xe, w}, {0, w}, {0, -w}};
}

std::vector<std::vector<std::array<double, 2>>> Flume::obstacle_outlines() const {
  std::vector<std::vector<std::array<double, 2>>> out;
  for (const auto& s : stakes()) {
    std::vector<std::array<double, 2>> ring;
    const int n = 16;
    for (int k = 0; k <= n; ++k) {
      const double a = 2 * std::numbers::pi * (k % n) / n;
      ring.push_back({s.x + s.radius * std::cos(a), s.y + s.radius * std::sin(a)});
    }
    out.push_back(std::move(ring));
  }
  for (const auto& b : wall_boxes())
    out.push_back({{b[0].x, b[0].y}, {b[1].x, b[0].y}, {b[1].x, b[1].y}, {b[0].x, b[1].y}, {b[0].x, b[0].y}});
  return out;
}

}  // namespace snowsph
