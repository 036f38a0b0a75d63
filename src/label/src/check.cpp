#include "rallies/label/check.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "rallies/core/error.hpp"
#include "rallies/io/hdf5_tables.hpp"
#include "rallies/sim/truth.hpp"

namespace fs = std::filesystem;

namespace rallies::label {

ErrorStats errorStats(std::vector<double> v) {
  ErrorStats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / double(v.size());
  const auto q = [&](double f) {
    const double pos = f * double(v.size() - 1);
    const auto i = std::size_t(pos);
    const double w = pos - double(i);
    return i + 1 < v.size() ? v[i] * (1 - w) + v[i + 1] * w : v[i];
  };
  s.median = q(0.5);
  s.p95 = q(0.95);
  s.max = v.back();
  return s;
}

namespace {

bool hasTable(const std::vector<std::string>& names, const std::string& n) {
  return std::find(names.begin(), names.end(), n) != names.end();
}

std::string frameTruthMissing(const fs::path& truth_file, const std::string& table) {
  return truth_file.string() + ": no table '" + table +
         "' (recordings simulated before frame-camera truth existed: simulate again)";
}

}  // namespace

void requireCheckTruth(const sim::RecordingInfo& rec) {
  const fs::path truth_file = rec.dir / "truth.h5";
  if (!fs::exists(truth_file))
    throw Error("'" + rec.dir.string() +
                "' has no truth.h5: --check needs a simulated recording (an imported one has no "
                "truth)");
  const auto names = io::listTables(truth_file);
  if (!hasTable(names, "ball")) throw Error(truth_file.string() + ": no table 'ball'");
  for (const auto& [name, file] : rec.frame_files)
    if (!hasTable(names, "frame_cameras/" + name))
      throw Error(frameTruthMissing(truth_file, "frame_cameras/" + name));
}

LabelCheck checkLabels(const sim::RecordingInfo& rec, const LabelResult& res) {
  const fs::path truth_file = rec.dir / "truth.h5";
  requireCheckTruth(rec);
  const auto names = io::listTables(truth_file);
  LabelCheck out;
  const sim::TruthBall ball(io::readTable(truth_file, "ball"));
  const auto contacts = readRecordingContacts(rec.dir);
  const auto nearContact = [&](TimeUs t, TimeUs tol) {
    for (const auto& c : contacts)
      if (std::abs(c.t_us - t) <= tol) return true;
    return false;
  };

  // Frame-camera detection.
  DetectionCheck total;
  std::vector<double> all_centre;
  Vec2 all_offset(0, 0);
  for (const auto& name : res.frame_cameras) {
    const std::string tname = "frame_cameras/" + name;
    if (!hasTable(names, tname)) throw Error(frameTruthMissing(truth_file, tname));
    const io::Table fv = io::readTable(truth_file, tname);
    const auto c_trig = fv.column("trigger_us"), c_u = fv.column("u_px"), c_r = fv.column("r_px"),
               c_in = fv.column("in_image"), c_occ = fv.column("occluded");
    const std::size_t cam = std::size_t(&rec.rig.camera(name) - rec.rig.cameras.data());
    std::map<TimeUs, std::vector<const FrameDetection*>> by_trigger;
    for (const auto& d : res.detections)
      if (d.camera == cam) by_trigger[d.trigger_us].push_back(&d);
    DetectionCheck dc;
    dc.camera = name;
    std::vector<double> centre;
    Vec2 offset(0, 0);
    for (std::size_t r = 0; r < fv.rows(); ++r) {
      const TimeUs trig = TimeUs(std::llround(fv.at(r, c_trig)));
      const Vec2 uv(fv.at(r, c_u), fv.at(r, c_u + 1));
      const double rad = fv.at(r, c_r);
      const double tol = std::max(2.0, rad);
      out.detection_tolerance_px = std::max(out.detection_tolerance_px, tol);
      const bool in_image = fv.at(r, c_in) > 0.5;
      const bool visible = in_image && fv.at(r, c_occ) <= 0.2;
      const auto it = by_trigger.find(trig);
      bool found = false;
      if (it != by_trigger.end()) {
        for (const FrameDetection* d : it->second) {
          const double e = (d->candidate.centre_px - uv).norm();
          const bool ok = in_image && e <= tol;
          ++dc.candidates;
          if (!ok)
            out.detection_errors.push_back({name, trig, DetectionError::Kind::False,
                                            d->candidate.centre_px, d->candidate.radius_px, uv, rad,
                                            fv.at(r, c_occ), d->used});
          if (ok) {
            ++dc.true_candidates;
            centre.push_back(e);
            offset += d->candidate.centre_px - uv;
            found = true;
          }
          if (d->used) {
            ++dc.used;
            if (ok) ++dc.true_used;
          }
        }
      }
      if (visible) {
        ++dc.visible;
        if (!found)
          out.detection_errors.push_back({name, trig, DetectionError::Kind::Miss, Vec2::Zero(), 0.0,
                                          uv, rad, fv.at(r, c_occ), false});
        if (found) ++dc.found;
      }
    }
    dc.centre_error_px = errorStats(centre);
    if (!centre.empty()) dc.mean_offset_px = offset / double(centre.size());
    all_offset += offset;
    all_centre.insert(all_centre.end(), centre.begin(), centre.end());
    total.visible += dc.visible;
    total.found += dc.found;
    total.candidates += dc.candidates;
    total.true_candidates += dc.true_candidates;
    total.used += dc.used;
    total.true_used += dc.true_used;
    out.detection.push_back(dc);
  }
  total.centre_error_px = errorStats(all_centre);
  if (!all_centre.empty()) total.mean_offset_px = all_offset / double(all_centre.size());
  out.detection.push_back(total);

  // Triangulation.
  std::vector<double> tri, tri_near;
  Vec3 tri_offset(0, 0, 0);
  for (const auto& p : res.points) {
    if (!ball.covers(p.t_us)) continue;
    const Vec3 pt = ball.at(p.t_us).p_m;
    const double e = (p.p_m - pt).norm() * 1e3;
    const bool near = nearContact(p.t_us, 5000);
    (near ? tri_near : tri).push_back(e);
    if (!near) tri_offset += (p.p_m - pt) * 1e3;
  }
  out.triangulation_error_mm = errorStats(tri);
  if (!tri.empty()) out.triangulation_mean_offset_mm = tri_offset / double(tri.size());
  out.triangulation_error_near_contact_mm = errorStats(tri_near);

  std::vector<double> fit;
  double sum2 = 0;
  double count = 0;
  for (const auto& s : res.segments) {
    for (int a = 0; a < 3; ++a) {
      fit.push_back(s.rms_m(a) * 1e3);
      sum2 += double(s.points) * s.rms_m(a) * s.rms_m(a) * 1e6;
      count += s.points;
    }
  }
  out.fit_rms_mm = errorStats(fit);
  out.fit_rms_pooled_mm = count > 0 ? std::sqrt(sum2 / count) : 0.0;

  // 1 kHz trajectory.
  std::map<TimeUs, const TrajectorySample*> traj;
  for (const auto& s : res.trajectory)
    if (s.segment >= 0) traj[s.t_us] = &s;
  std::vector<double> pe, ve, ve_away;
  for (std::size_t r = 0; r < ball.rows(); ++r) {
    const TimeUs t = ball.time(r);
    ++out.truth_samples;
    const auto it = traj.find(t);
    if (it == traj.end()) continue;
    ++out.labelled_samples;
    const auto truth = ball.at(t);
    const Vec3& pt = truth.p_m;
    const Vec3& vt = truth.v_mps;
    pe.push_back((it->second->p_m - pt).norm() * 1e3);
    const double dv = (it->second->v_mps - vt).norm();
    ve.push_back(dv);
    if (!nearContact(t, 5000)) ve_away.push_back(dv);
  }
  out.position_error_mm = errorStats(pe);
  out.velocity_error_mps = errorStats(ve);
  out.velocity_error_away_mps = errorStats(ve_away);

  // Automatic contacts against the recording's, inside the tracked span: a contact needs three
  // points after it (the deviating one and the two that confirm it) and three before to be
  // detectable at all; one in the last 15 ms of a recording is not.
  if (!res.points.empty()) {
    std::vector<ContactEstimate> ref;
    for (const auto& c : contacts) {
      const auto before = std::count_if(res.points.begin(), res.points.end(),
                                        [&](const TrackPoint& p) { return p.t_us < c.t_us; });
      const auto after = std::ptrdiff_t(res.points.size()) - before;
      if (before >= 3 && after >= 3) ref.push_back(c);
    }
    out.contacts = matchContacts(ref, res.auto_contacts, TimeUs(out.contact_tolerance_ms * 1000));
  }

  // Event-camera labels.
  for (const auto& cl : res.cameras) {
    const std::string tname = "cameras/" + cl.camera;
    if (!hasTable(names, tname)) continue;  // camera not simulated
    const io::Table tv = io::readTable(truth_file, tname);
    const auto c_t = tv.column("t_us"), c_u = tv.column("u_px"), c_r = tv.column("r_px"),
               c_vu = tv.column("vu_px_per_ms"), c_in = tv.column("in_image"),
               c_occ = tv.column("occluded");
    std::map<TimeUs, std::size_t> rows;
    for (std::size_t r = 0; r < tv.rows(); ++r) rows[TimeUs(std::llround(tv.at(r, c_t)))] = r;
    EventCameraCheck ec;
    ec.camera = cl.camera;
    std::vector<double> ce, re, ae, vel;
    std::size_t agree = 0, compared = 0;
    Vec2 offset_sum(0, 0);
    for (const auto& l : cl.labels) {
      const auto it = rows.find(l.t_us);
      if (it == rows.end()) continue;
      const std::size_t r = it->second;
      const bool in_image = tv.at(r, c_in) > 0.5;
      const bool truth_visible = in_image && tv.at(r, c_occ) <= 0.8;
      ++compared;
      if (truth_visible == l.visible()) ++agree;
      if (!in_image || !l.in_image) continue;
      ++ec.labels;
      const Vec2 uv(tv.at(r, c_u), tv.at(r, c_u + 1));
      const Vec2 v(tv.at(r, c_vu), tv.at(r, c_vu + 1));
      ce.push_back((l.centre_px - uv).norm());
      offset_sum += l.centre_px - uv;
      re.push_back(std::abs(l.radius_px - tv.at(r, c_r)));
      vel.push_back((l.velocity_px_per_ms - v).norm());
      if (v.norm() > 0.5 && l.velocity_px_per_ms.norm() > 1e-9) {
        const double c = std::clamp(
            v.dot(l.velocity_px_per_ms) / (v.norm() * l.velocity_px_per_ms.norm()), -1.0, 1.0);
        ae.push_back(std::acos(c) * 180.0 / kPi);
      }
    }
    if (!ce.empty()) ec.mean_offset_px = offset_sum / double(ce.size());
    ec.centre_error_px = errorStats(ce);
    ec.radius_error_px = errorStats(re);
    ec.velocity_angle_deg = errorStats(ae);
    ec.velocity_error_px_per_ms = errorStats(vel);
    ec.visibility_agreement = compared ? double(agree) / double(compared) : 0;
    out.event_cameras.push_back(ec);
  }

  // Spin of every segment the spin cameras saw.
  out.segments = res.segments.size();
  for (std::size_t s = 0; s < res.segments.size() && s < res.spins.size(); ++s) {
    TimeUs t0 = 0, t1 = 0;
    int n = 0;
    for (const auto& o : res.orientations)
      if (o.segment == int(s) && o.estimate.ok) {
        t0 = n ? std::min(t0, o.t_us) : o.t_us;
        t1 = n ? std::max(t1, o.t_us) : o.t_us;
        ++n;
      }
    if (n == 0) continue;
    const SpinEstimate& e = res.spins[s];
    SpinSegmentCheck sc;
    sc.segment = int(s);
    const Vec3 wt = ball.at((t0 + t1) / 2).w_radps;
    sc.truth_rps = wt.norm() / (2 * kPi);
    sc.status = e.status;
    sc.orientations = n;
    if (e.status != SpinStatus::TooFew) {
      const double m = e.w_radps.norm();
      const double nan = std::numeric_limits<double>::quiet_NaN();
      sc.magnitude_error_rps = std::abs(m - wt.norm()) / (2 * kPi);
      const bool spins = sc.truth_rps >= 1.0;
      sc.magnitude_error_pct = spins ? 100.0 * std::abs(m - wt.norm()) / wt.norm() : nan;
      sc.axis_error_deg =
          spins && m > 0 ? std::atan2(e.w_radps.cross(wt).norm(), e.w_radps.dot(wt)) * 180 / kPi
                         : nan;
    }
    out.spin.push_back(sc);
  }
  return out;
}

std::vector<SpinBin> summariseSpin(const std::vector<SpinSegmentCheck>& rows) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<SpinBin> bins;
  for (const auto& [lo, hi] : std::vector<std::pair<double, double>>{
           {0, 30}, {30, 60}, {60, 90}, {90, 120}, {120, inf}, {0, 90}, {0, inf}}) {
    SpinBin b;
    b.lo_rps = lo;
    b.hi_rps = hi;
    bins.push_back(b);
  }
  for (auto& b : bins) {
    std::vector<double> mag, mag_rps, axis;
    for (const auto& r : rows) {
      if (r.truth_rps < b.lo_rps || r.truth_rps >= b.hi_rps) continue;
      ++b.segments;
      b.ok += r.status == SpinStatus::Ok;
      b.ambiguous += r.status == SpinStatus::Ambiguous;
      b.too_few += r.status == SpinStatus::TooFew;
      b.wrong += r.wrong();
      if (r.status == SpinStatus::Ok) {
        mag_rps.push_back(r.magnitude_error_rps);
        if (r.truth_rps >= 1.0) {
          mag.push_back(r.magnitude_error_pct);
          axis.push_back(r.axis_error_deg);
        }
      }
    }
    b.magnitude_error_pct = errorStats(mag);
    b.magnitude_error_rps = errorStats(mag_rps);
    b.axis_error_deg = errorStats(axis);
  }
  return bins;
}

}  // namespace rallies::label
