#include "rallies/sim/scene.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace rallies::sim {

Primitive sphere(const Vec3& c, double r, const Vec3& rgb, int object) {
  Primitive p;
  p.kind = Primitive::Kind::Sphere;
  p.a = c;
  p.radius_m = r;
  p.rgb = rgb;
  p.object = object;
  return p;
}

Primitive capsule(const Vec3& a, const Vec3& b, double r, const Vec3& rgb, int object) {
  Primitive p;
  p.kind = Primitive::Kind::Capsule;
  p.a = a;
  p.b = b;
  p.radius_m = r;
  p.rgb = rgb;
  p.object = object;
  return p;
}

Primitive box(const Vec3& centre, const Vec3& half, const Vec3& rgb, const Mat3& R) {
  Primitive p;
  p.kind = Primitive::Kind::Box;
  p.a = centre;
  p.half_m = half;
  p.R = R;
  p.rgb = rgb;
  return p;
}

Primitive disc(const Vec3& centre, const Vec3& normal, double r, const Vec3& rgb, int object) {
  Primitive p;
  p.kind = Primitive::Kind::Disc;
  p.a = centre;
  p.b = normal.normalized();
  p.radius_m = r;
  p.rgb = rgb;
  p.object = object;
  return p;
}

const std::vector<Vec3>& ballDots() {
  // Random sequential placement on the sphere with a fixed seed (std::mt19937_64's output is
  // fixed by the standard, and the doubles are made from its bits here), at least
  // kBallDotMinSeparationRad between dot centres so that neighbours never merge. The seed is the
  // best of seeds 1 to 1500 for identification: no rotation that maps one pair of dots onto
  // another maps more than 4 further dots within 5 degrees of dots, and 96 % of random views
  // (dots within 60 degrees of the line of sight) identify the orientation uniquely.
  static const std::vector<Vec3> dots = [] {
    std::mt19937_64 gen(429);
    const auto unit = [&gen] { return double(gen() >> 11) * 0x1.0p-53; };
    const double max_cos = std::cos(kBallDotMinSeparationRad);
    std::vector<Vec3> d;
    while (d.size() < std::size_t(kBallDotCount)) {
      const double z = 2.0 * unit() - 1.0;
      const double phi = 2.0 * kPi * unit();
      const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
      const Vec3 u(s * std::cos(phi), s * std::sin(phi), z);
      if (std::all_of(d.begin(), d.end(), [&](const Vec3& x) { return u.dot(x) < max_cos; }))
        d.push_back(u);
    }
    return d;
  }();
  return dots;
}

namespace {

constexpr double kEps = 1e-6;

// Sphere hit with the origin's part given: oc = o - c, cc = |oc|^2 - r^2 (prepared rays share
// them).
bool preparedSphereHit(const Vec3& oc, double cc, const Vec3& d, double t_max, double& t) {
  const double b = oc.dot(d);
  const double disc = b * b - cc;
  if (disc < 0) return false;
  const double s = std::sqrt(disc);
  double tt = -b - s;
  if (tt < kEps) tt = -b + s;
  if (tt < kEps || tt >= t_max) return false;
  t = tt;
  return true;
}

bool sphereHit(const Vec3& c, double r, const Vec3& o, const Vec3& d, double t_max, double& t) {
  const Vec3 oc = o - c;
  return preparedSphereHit(oc, oc.squaredNorm() - r * r, d, t_max, t);
}

Vec3 texturedRgb(const Primitive& p, const Vec3& x) {
  switch (p.texture) {
    case Texture::None:
      return p.rgb;
    case Texture::TableLines: {
      const Vec3 q = p.R.transpose() * (x - p.a);
      const bool top = q.z() > p.half_m.z() - 1e-4;
      if (!top) return p.rgb;
      const bool border =
          std::abs(q.x()) > p.half_m.x() - 0.02 || std::abs(q.y()) > p.half_m.y() - 0.02;
      const bool centre = std::abs(q.y()) < 0.0015;
      return (border || centre) ? Vec3(0.85, 0.85, 0.85) : p.rgb;
    }
    case Texture::BallDots: {
      static const double dot_cos = std::cos(kBallDotRadiusRad);
      const Vec3 u = p.orientation.transpose() * (x - p.a).normalized();
      for (const Vec3& dot : ballDots()) {
        if (u.dot(dot) > dot_cos) return Vec3(0.04, 0.03, 0.03);
      }
      return p.rgb;
    }
    case Texture::Floor: {
      const int ix = static_cast<int>(std::floor(x.x() / 0.5));
      const int iy = static_cast<int>(std::floor(x.y() / 0.5));
      return ((ix + iy) & 1) ? p.rgb : p.rgb * 0.9;
    }
  }
  return p.rgb;
}

/// Slab test of a box of half extents `half` in its own frame (ray origin ol, direction dl): the
/// entry parameter in (kEps, t_max) and the entry face (axis, outward sign); rays starting inside
/// are ignored.
bool boxSlab(const Vec3& half, const Vec3& ol, const Vec3& dl, double t_max, double& t, int& axis,
             double& sign) {
  double t0 = -1e300, t1 = 1e300;
  axis = -1;
  sign = 1;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(dl[i]) < 1e-15) {
      if (std::abs(ol[i]) > half[i]) return false;
      continue;
    }
    double ta = (-half[i] - ol[i]) / dl[i];
    double tb = (half[i] - ol[i]) / dl[i];
    double s = -1;
    if (ta > tb) {
      std::swap(ta, tb);
      s = 1;
    }
    if (ta > t0) {
      t0 = ta;
      axis = i;
      sign = s;
    }
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  if (t0 < kEps || t0 >= t_max || axis < 0) return false;  // inside or behind: ignore
  t = t0;
  return true;
}

}  // namespace

bool intersect(const Primitive& p, const Vec3& o, const Vec3& d, double t_max, Hit& hit) {
  double t = 0;
  Vec3 n = Vec3::Zero();
  switch (p.kind) {
    case Primitive::Kind::Sphere: {
      if (!sphereHit(p.a, p.radius_m, o, d, t_max, t)) return false;
      n = (o + t * d - p.a) / p.radius_m;
      break;
    }
    case Primitive::Kind::Capsule: {
      // Infinite cylinder around the axis, then the end spheres.
      const Vec3 ba = p.b - p.a;
      const double baba = ba.squaredNorm();
      const Vec3 oa = o - p.a;
      const double bard = ba.dot(d);
      const double baoa = ba.dot(oa);
      const double rdoa = d.dot(oa);
      const double oaoa = oa.squaredNorm();
      const double r = p.radius_m;
      const double a = baba - bard * bard;
      const double b = baba * rdoa - baoa * bard;
      const double c = baba * oaoa - baoa * baoa - r * r * baba;
      const double h = b * b - a * c;
      if (h < 0) return false;
      bool found = false;
      if (a > 1e-12) {
        const double tc = (-b - std::sqrt(h)) / a;
        const double y = baoa + tc * bard;
        if (tc > kEps && tc < t_max && y > 0 && y < baba) {
          t = tc;
          const Vec3 x = o + t * d;
          const Vec3 axis_pt = p.a + ba * (y / baba);
          n = (x - axis_pt) / r;
          found = true;
        }
      }
      if (!found) {
        double ts = 0;
        double best = t_max;
        for (const Vec3* end : {&p.a, &p.b}) {
          if (sphereHit(*end, r, o, d, best, ts)) {
            best = ts;
            t = ts;
            n = (o + t * d - *end) / r;
            found = true;
          }
        }
      }
      if (!found) return false;
      break;
    }
    case Primitive::Kind::Box: {
      int axis = -1;
      double sign = 1;
      if (!boxSlab(p.half_m, p.R.transpose() * (o - p.a), p.R.transpose() * d, t_max, t, axis,
                   sign)) {
        return false;
      }
      Vec3 nl = Vec3::Zero();
      nl[axis] = sign;
      n = p.R * nl;
      break;
    }
    case Primitive::Kind::Disc: {
      const double denom = p.b.dot(d);
      if (std::abs(denom) < 1e-12) return false;
      t = p.b.dot(p.a - o) / denom;
      if (t < kEps || t >= t_max) return false;
      if ((o + t * d - p.a).squaredNorm() > p.radius_m * p.radius_m) return false;
      n = denom < 0 ? p.b : Vec3(-p.b);
      break;
    }
  }
  hit.t = t;
  hit.n = n;
  hit.rgb = texturedRgb(p, o + t * d);
  hit.object = p.object;
  return true;
}

RayPrepared prepareRays(const Primitive& p, const Vec3& origin) {
  RayPrepared q;
  q.p = &p;
  q.o = origin;
  q.oa = origin - p.a;
  q.oa2 = q.oa.squaredNorm() - p.radius_m * p.radius_m;
  if (p.kind == Primitive::Kind::Box) q.ol = p.R.transpose() * (origin - p.a);
  if (p.kind == Primitive::Kind::Capsule) {
    q.ob = origin - p.b;
    q.ob2 = q.ob.squaredNorm() - p.radius_m * p.radius_m;
    q.ba = p.b - p.a;
    q.baba = q.ba.squaredNorm();
    q.baoa = q.ba.dot(q.oa);
    q.c_cyl = q.baba * q.oa.squaredNorm() - q.baoa * q.baoa - p.radius_m * p.radius_m * q.baba;
  }
  return q;
}

namespace {

// hitDistance by kind (inlined into the span loops of nearestHits).
inline bool capsuleDistance(const RayPrepared& q, const Vec3& d, double t_max, double& t) {
  // As intersect(): the infinite cylinder between the end planes, then the end spheres.
  const double bard = q.ba.dot(d);
  const double rdoa = d.dot(q.oa);
  const double a = q.baba - bard * bard;
  const double b = q.baba * rdoa - q.baoa * bard;
  const double h = b * b - a * q.c_cyl;
  if (h < 0) return false;
  if (a > 1e-12) {
    const double tc = (-b - std::sqrt(h)) / a;
    const double y = q.baoa + tc * bard;
    if (tc > kEps && tc < t_max && y > 0 && y < q.baba) {
      t = tc;
      return true;
    }
  }
  bool found = false;
  double best = t_max, ts = 0;
  if (preparedSphereHit(q.oa, q.oa2, d, best, ts)) {
    best = ts;
    found = true;
  }
  if (preparedSphereHit(q.ob, q.ob2, d, best, ts)) {
    best = ts;
    found = true;
  }
  if (found) t = best;
  return found;
}

inline bool discDistance(const RayPrepared& q, const Vec3& d, double t_max, double& t) {
  const Primitive& p = *q.p;
  const double denom = p.b.dot(d);
  if (std::abs(denom) < 1e-12) return false;
  const double tt = -p.b.dot(q.oa) / denom;
  if (tt < kEps || tt >= t_max) return false;
  if ((q.oa + tt * d).squaredNorm() > p.radius_m * p.radius_m) return false;
  t = tt;
  return true;
}

inline bool boxDistance(const RayPrepared& q, const Vec3& d, double t_max, double& t) {
  int axis = -1;
  double sign = 1;
  return boxSlab(q.p->half_m, q.ol, q.p->R.transpose() * d, t_max, t, axis, sign);
}

inline bool sphereDistance(const RayPrepared& q, const Vec3& d, double t_max, double& t) {
  return preparedSphereHit(q.oa, q.oa2, d, t_max, t);
}

template <bool (*Distance)(const RayPrepared&, const Vec3&, double, double&)>
void nearestHitsOf(const RayPrepared& q, const Vec3* d, int n, double* best_t, int* winner,
                   int id) {
  for (int k = 0; k < n; ++k) {
    double t = 0;
    if (Distance(q, d[k], best_t[k], t)) {
      best_t[k] = t;
      winner[k] = id;
    }
  }
}

}  // namespace

bool hitDistance(const RayPrepared& q, const Vec3& d, double t_max, double& t) {
  switch (q.p->kind) {
    case Primitive::Kind::Sphere:
      return sphereDistance(q, d, t_max, t);
    case Primitive::Kind::Capsule:
      return capsuleDistance(q, d, t_max, t);
    case Primitive::Kind::Disc:
      return discDistance(q, d, t_max, t);
    case Primitive::Kind::Box:
      return boxDistance(q, d, t_max, t);
  }
  return false;
}

void nearestHits(const RayPrepared& q, const Vec3* d, int n, double* best_t, int* winner, int id) {
  switch (q.p->kind) {
    case Primitive::Kind::Sphere:
      return nearestHitsOf<sphereDistance>(q, d, n, best_t, winner, id);
    case Primitive::Kind::Capsule:
      return nearestHitsOf<capsuleDistance>(q, d, n, best_t, winner, id);
    case Primitive::Kind::Disc:
      return nearestHitsOf<discDistance>(q, d, n, best_t, winner, id);
    case Primitive::Kind::Box:
      return nearestHitsOf<boxDistance>(q, d, n, best_t, winner, id);
  }
}

void limbHit(const RayPrepared& q, const Vec3& d, Hit& hit) {
  const Primitive& p = *q.p;
  const double s = -q.oa.dot(d);  // along the ray to the centre's closest approach
  Vec3 n = q.o + s * d - p.a;
  if (n.squaredNorm() < 1e-24) n = d.unitOrthogonal();
  n.normalize();
  const Vec3 x = p.a + p.radius_m * n;
  hit.t = s;
  hit.n = n;
  hit.rgb = texturedRgb(p, x);
  hit.object = p.object;
}

void hitAt(const RayPrepared& q, const Vec3& d, double t, Hit& hit) {
  const Primitive& p = *q.p;
  const Vec3 x = q.o + t * d;
  switch (p.kind) {
    case Primitive::Kind::Sphere:
      hit.n = (x - p.a) / p.radius_m;
      break;
    case Primitive::Kind::Capsule: {
      const double y = q.baba > 0 ? std::clamp((x - p.a).dot(q.ba) / q.baba, 0.0, 1.0) : 0.0;
      hit.n = (x - (p.a + q.ba * y)) / p.radius_m;
      break;
    }
    case Primitive::Kind::Disc:
      hit.n = p.b.dot(d) < 0 ? p.b : Vec3(-p.b);
      break;
    case Primitive::Kind::Box: {
      int axis = -1;
      double sign = 1;
      double te = 0;
      if (boxSlab(p.half_m, q.ol, p.R.transpose() * d, t * (1 + 1e-12) + 1e-12, te, axis, sign)) {
        Vec3 nl = Vec3::Zero();
        nl[axis] = sign;
        hit.n = p.R * nl;
      }
      break;
    }
  }
  hit.t = t;
  hit.rgb = texturedRgb(p, x);
  hit.object = p.object;
}

void boundingSphere(const Primitive& p, Vec3& centre, double& radius) {
  switch (p.kind) {
    case Primitive::Kind::Sphere:
    case Primitive::Kind::Disc:
      centre = p.a;
      radius = p.radius_m;
      return;
    case Primitive::Kind::Capsule:
      centre = 0.5 * (p.a + p.b);
      radius = 0.5 * (p.b - p.a).norm() + p.radius_m;
      return;
    case Primitive::Kind::Box:
      centre = p.a;
      radius = p.half_m.norm();
      return;
  }
}

LabLook labLook(char lab) {
  // Lab A: a hall lit by many diffuse ceiling lights (ambient share 0.6). The ambient share and
  // the event cameras' nominal contrast (RecordingConfig) set the event rates; they were chosen
  // so that simulated rates come near the paper's Table I (docs/simulation.md).
  LabLook look;
  look.ambient = 0.6;
  if (lab == 'B' || lab == 'b') {
    look.floor_rgb = Vec3(0.20, 0.22, 0.26);
    look.wall_rgb = Vec3(0.15, 0.14, 0.12);
    look.table_rgb = Vec3(0.05, 0.22, 0.10);
    look.light_dir = Vec3(-0.3, 0.4, 1.0);
    look.ambient = 0.5;
    look.light_level = 0.45;
    look.cage_half_x_m = 4.2;
    look.cage_half_y_m = 3.0;
    look.cage_height_m = 2.8;
  }
  return look;
}

LabLook randomiseLook(LabLook look, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const auto withLuminance = [](const Vec3& rgb, double lum) -> Vec3 {
    return rgb * (lum / luminance(rgb));
  };
  // Table: between a blue and a green top. The draws are made one by one, in a fixed order.
  const Vec3 blue(0.15, 0.35, 1.0), green(0.2, 1.0, 0.45);
  const double t = u(rng);
  const double table_lum = 0.06 + 0.19 * u(rng);
  const Vec3 table = (1 - t) * blue + t * green;
  look.table_rgb = withLuminance(table, table_lum);
  // Floor and walls: greys with a tint of up to +-25 % per channel.
  const auto tinted = [&](double lo, double hi) -> Vec3 {
    Vec3 tint;
    for (int c = 0; c < 3; ++c) tint[c] = 1 + 0.5 * (u(rng) - 0.5);
    const double lum = lo + (hi - lo) * u(rng);
    return withLuminance(tint, lum);
  };
  look.floor_rgb = tinted(0.08, 0.35);
  look.wall_rgb = tinted(0.03, 0.2);
  return look;
}

LabLook randomiseLight(LabLook look, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double elevation = (50.0 + 35.0 * u(rng)) * kPi / 180.0;
  const double azimuth = 2.0 * kPi * u(rng);
  look.light_dir = Vec3(std::cos(elevation) * std::cos(azimuth),
                        std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  look.ambient = 0.4 + 0.3 * u(rng);
  return look;
}

std::vector<Primitive> staticScene(const LabLook& look, const TableGeometry& t) {
  std::vector<Primitive> s;
  const double fz = t.floor_z_m;
  Primitive floor = box(Vec3(0, 0, fz - 0.05), Vec3(20, 20, 0.05), look.floor_rgb);
  floor.texture = Texture::Floor;
  s.push_back(floor);
  const double hx = look.cage_half_x_m, hy = look.cage_half_y_m, h = look.cage_height_m;
  const double zc = fz + 0.5 * h;
  s.push_back(box(Vec3(hx + 0.05, 0, zc), Vec3(0.05, hy + 0.1, 0.5 * h), look.wall_rgb));
  s.push_back(box(Vec3(-hx - 0.05, 0, zc), Vec3(0.05, hy + 0.1, 0.5 * h), look.wall_rgb));
  s.push_back(box(Vec3(0, hy + 0.05, zc), Vec3(hx + 0.1, 0.05, 0.5 * h), look.wall_rgb * 1.2));
  s.push_back(box(Vec3(0, -hy - 0.05, zc), Vec3(hx + 0.1, 0.05, 0.5 * h), look.wall_rgb * 1.2));
  Primitive top = box(Vec3(0, 0, t.surface_z_m - 0.0125),
                      Vec3(t.halfLength(), t.halfWidth(), 0.0125), look.table_rgb);
  top.texture = Texture::TableLines;
  s.push_back(top);
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      s.push_back(box(Vec3(sx * (t.halfLength() - 0.25), sy * (t.halfWidth() - 0.15),
                           0.5 * (fz + t.surface_z_m - 0.025)),
                      Vec3(0.03, 0.03, 0.5 * (t.surface_z_m - 0.025 - fz)), look.leg_rgb));
    }
  }
  s.push_back(box(Vec3(0, 0, t.surface_z_m + 0.5 * t.net_height_m),
                  Vec3(0.002, t.netHalfWidth(), 0.5 * t.net_height_m), look.net_rgb));
  return s;
}

Vec3 shade(const Hit& hit, const LabLook& look) {
  return shade(hit, look, look.light_dir.normalized());
}

Vec3 shade(const Hit& hit, const LabLook& look, const Vec3& light_unit) {
  const double diffuse = std::max(0.0, hit.n.dot(light_unit));
  return hit.rgb * (look.light_level * (look.ambient + (1.0 - look.ambient) * diffuse));
}

}  // namespace rallies::sim
