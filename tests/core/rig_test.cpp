// Rig files: validation errors with their location, the YAML round trip, coverage, and the
// shipped lab rigs.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/core/table.hpp"
#include "rallies/test_support/error_of.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies {
namespace {

// Line numbers matter: the tests below edit single lines and expect them in the messages.
const std::vector<std::string> kBase = {
    "name: test",                                         // 1
    "cameras:",                                           // 2
    "  - name: ev",                                       // 3
    "    kind: event",                                    // 4
    "    resolution: [1280, 720]",                        // 5
    "    intrinsics: [850, 850, 640, 360]",               // 6
    "    distortion: [-0.08, 0.05, 0.0001, -0.0002]",     // 7
    "    position: [2, 1.6, 1.9]",                        // 8
    "    look_at: [0, 0, 0]",                             // 9
    "  - name: fr",                                       // 10
    "    kind: frame",                                    // 11
    "    resolution: [1440, 1080]",                       // 12
    "    intrinsics: [1000, 1000, 720, 540]",             // 13
    "    position: [-3, 0, 2.4]",                         // 14
    "    rotation: [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]",  // 15
    "    frame_rate_hz: 200",                             // 16
    "    exposure_us: 1000",                              // 17
    "    bayer: RGGB",                                    // 18
};
constexpr const char* kSource = "test_rig.yaml";

std::string join(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}
/// The base text with line `line` (1-based) replaced; an empty replacement deletes it.
std::string withLine(int line, const std::string& replacement) {
  std::vector<std::string> lines = kBase;
  if (replacement.empty()) {
    lines.erase(lines.begin() + (line - 1));
  } else {
    lines[static_cast<std::size_t>(line - 1)] = replacement;
  }
  return join(lines);
}
std::string withInserted(int after_line, const std::string& text) {
  std::vector<std::string> lines = kBase;
  lines.insert(lines.begin() + after_line, text);
  return join(lines);
}

/// Parses `text` and expects an Error naming the source and `line`, containing `needle`.
void expectRigError(const std::string& text, int line, const std::string& needle) {
  try {
    (void)parseRig(text, kSource);
    ADD_FAILURE() << "no error, expected: " << needle;
  } catch (const Error& e) {
    const std::string msg = e.what();
    const std::string where = std::string(kSource) + ":" + std::to_string(line) + ":";
    EXPECT_EQ(msg.rfind(where, 0), 0u) << "expected '" << where << "' first in: " << msg;
    EXPECT_NE(msg.find(needle), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

TEST(RigParse, BaseIsValid) {
  const Rig rig = parseRig(join(kBase), kSource);
  ASSERT_EQ(rig.cameras.size(), 2u);
  EXPECT_EQ(rig.name, "test");
  const CameraModel& ev = rig.camera("ev");
  EXPECT_EQ(ev.kind, CameraKind::Event);
  EXPECT_EQ(ev.width_px, 1280);
  EXPECT_EQ(ev.distortion.p2, -0.0002);
  EXPECT_EQ(ev.world_from_camera.t, Vec3(2, 1.6, 1.9));
  const CameraModel& fr = rig.camera("fr");
  EXPECT_EQ(fr.kind, CameraKind::Frame);
  EXPECT_EQ(fr.frame_rate_hz, 200);
  EXPECT_EQ(fr.bayer_pattern, "RGGB");
  EXPECT_TRUE(fr.distortion.isZero());
  // The rotation's third column is the optical axis: +x in the world.
  EXPECT_EQ(fr.world_from_camera.R.col(2), Vec3(1, 0, 0));
  // The default play volume.
  EXPECT_EQ(rig.volume.min_m, PlayVolume{}.min_m);
  EXPECT_EQ(rig.indicesOf(CameraKind::Frame), std::vector<std::size_t>{1});
  EXPECT_THROW((void)rig.camera("nope"), Error);
}

TEST(RigParse, UnknownKey) {
  expectRigError(withLine(6, "    intrinsic: [850, 850, 640, 360]"), 6, "unknown key 'intrinsic'");
  expectRigError(withLine(6, "    intrinsic: [850, 850, 640, 360]"), 6, "allowed: name, kind");
  expectRigError(withLine(1, "nmae: test"), 1, "unknown key 'nmae'");
}

TEST(RigParse, MissingField) {
  expectRigError(withLine(8, ""), 3, "cameras[0]: missing field 'position'");
  expectRigError(withLine(5, ""), 3, "missing field 'resolution'");
  expectRigError(withLine(16, ""), 10, "cameras[1]: missing field 'frame_rate_hz'");
  expectRigError(withLine(17, ""), 10, "missing field 'exposure_us'");
}

TEST(RigParse, NonPositiveFocalLength) {
  expectRigError(withLine(6, "    intrinsics: [0, 850, 640, 360]"), 6, "focal lengths");
  expectRigError(withLine(13, "    intrinsics: [1000, -1000, 720, 540]"), 13, "focal lengths");
}

TEST(RigParse, WrongLengthIntrinsics) {
  expectRigError(withLine(13, "    intrinsics: [1000, 1000, 720]"), 13,
                 "cameras[1].intrinsics: expected 4 numbers, got 3");
  expectRigError(withLine(7, "    distortion: [-0.08, 0.05]"), 7, "expected 4 numbers, got 2");
  expectRigError(withLine(5, "    resolution: [1280.5, 720]"), 5, "two positive integers");
  expectRigError(withLine(5, "    resolution: [3000000000, 720]"), 5, "at most 16384");
  expectRigError(withLine(5, "    resolution: [65535, 720]"), 5, "at most 16384");
}

TEST(RigParse, ValuesBeyondAnyLabAreNamedAtTheirKey) {
  // A typo's 1e300 (or 1e-300) had passed, or failed as a folding distortion or a zero viewing
  // direction: each is named at its own key.
  expectRigError(withLine(6, "    intrinsics: [1e300, 850, 640, 360]"), 6,
                 "focal lengths fx = 1e+300, fy = 850 px: expected 1 to 100000 px");
  expectRigError(withLine(6, "    intrinsics: [850, 1e-300, 640, 360]"), 6, "expected 1 to 100000");
  expectRigError(withLine(8, "    position: [1e300, 1.6, 1.9]"), 8,
                 "cameras[0].position: more than 100 m from the world's origin");
  expectRigError(withLine(9, "    look_at: [0, -1e9, 0]"), 9,
                 "cameras[0].look_at: more than 100 m");
  expectRigError("name: x\nplay_volume:\n  min: [0, 0, 0]\n  max: [1e300, 1, 1]\ncameras: []\n", 4,
                 "play_volume.max: more than 100 m");
}

TEST(RigParse, RotationNotOrthonormal) {
  expectRigError(withLine(15, "    rotation: [[0, 0, 1.1], [-1, 0, 0], [0, -1, 0]]"), 15,
                 "not orthonormal");
  expectRigError(withLine(15, "    rotation: [[0, 0, 1], [1, 0, 0], [0, -1, 0]]"), 15,
                 "determinant -1 (a reflection");
  expectRigError(withLine(15, "    rotation: [[0, 0, 1], [-1, 0, 0]]"), 15, "3 rows of 3 numbers");
}

TEST(RigParse, RotationAndLookAt) {
  expectRigError(withInserted(15, "    look_at: [0, 0, 0]"), 10, "exactly one of 'rotation'");
  expectRigError(withLine(9, ""), 3, "exactly one of 'rotation'");
  expectRigError(withLine(9, "    look_at: [2, 1.6, 0]"), 9, "parallel to the up vector");
}

TEST(RigParse, DuplicateName) {
  expectRigError(withLine(10, "  - name: ev"), 10, "duplicate camera name 'ev'");
}

TEST(RigParse, ACameraNameMustNameFiles) {
  // It names the camera's files in a recording: no folders, no hidden names.
  expectRigError(withLine(10, "  - name: ../ev"), 10, "camera name '../ev': use 1 to 64 letters");
  expectRigError(withLine(10, "  - name: .hidden"), 10, "camera name '.hidden'");
  expectRigError(withLine(10, "  - name: a b"), 10, "camera name 'a b'");
}

TEST(RigParse, OtherBadValues) {
  expectRigError(withLine(4, "    kind: video"), 4, "expected 'event' or 'frame'");
  expectRigError(withLine(6, "    intrinsics: [850, 850, 1640, 360]"), 3, "principal point");
  expectRigError(withLine(17, "    exposure_us: 6000"), 10, "at most one frame period");
  expectRigError(withLine(18, "    bayer: RGBG"), 18, "expected one of RGGB");
  expectRigError(withInserted(9, "    frame_rate_hz: 100"), 3, "frame cameras only");
  expectRigError(withInserted(7, "    distortion_model: equidistant"), 8, "only 'radtan'");
  expectRigError(withLine(8, "    position: [2, abc, 1.9]"), 8, "position[1]: expected a number");
  expectRigError("name: x\ncameras: []\n", 2, "non-empty list of cameras");
  expectRigError("name: x\nplay_volume: {min: [0, 0, 0], max: [1, 0, 1]}\ncameras: []\n", 2,
                 "max must exceed min");
  expectRigError("name: [x\n", 2, "invalid YAML");
}

TEST(RigLoad, ErrorsNameTheFile) {
  const test_support::TempDir tmp("rig_bad");
  const auto file = tmp / "bad.yaml";
  {
    std::ofstream out(file);
    out << withLine(13, "    intrinsics: [1000, 1000, 720]");
  }
  try {
    (void)loadRig(file);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(file.string() + ":13: ", 0), 0u) << e.what();
  }
  try {
    (void)loadRig("/nonexistent/rig.yaml");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot read rig file '/nonexistent/rig.yaml'"),
              std::string::npos);
  }
}

// ---- round trip -----------------------------------------------------------------------------

void expectSameRig(const Rig& a, const Rig& b) {
  constexpr double kTol = 1e-12;
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.description, b.description);
  EXPECT_LE((a.volume.min_m - b.volume.min_m).cwiseAbs().maxCoeff(), kTol);
  EXPECT_LE((a.volume.max_m - b.volume.max_m).cwiseAbs().maxCoeff(), kTol);
  EXPECT_EQ(a.volume.exclude_under_table, b.volume.exclude_under_table);
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (std::size_t i = 0; i < a.cameras.size(); ++i) {
    const CameraModel& x = a.cameras[i];
    const CameraModel& y = b.cameras[i];
    SCOPED_TRACE(x.name);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.kind, y.kind);
    EXPECT_EQ(x.width_px, y.width_px);
    EXPECT_EQ(x.height_px, y.height_px);
    EXPECT_NEAR(x.fx_px, y.fx_px, kTol);
    EXPECT_NEAR(x.fy_px, y.fy_px, kTol);
    EXPECT_NEAR(x.cx_px, y.cx_px, kTol);
    EXPECT_NEAR(x.cy_px, y.cy_px, kTol);
    EXPECT_NEAR(x.distortion.k1, y.distortion.k1, kTol);
    EXPECT_NEAR(x.distortion.k2, y.distortion.k2, kTol);
    EXPECT_NEAR(x.distortion.p1, y.distortion.p1, kTol);
    EXPECT_NEAR(x.distortion.p2, y.distortion.p2, kTol);
    EXPECT_LE((x.world_from_camera.R - y.world_from_camera.R).cwiseAbs().maxCoeff(), kTol);
    EXPECT_LE((x.world_from_camera.t - y.world_from_camera.t).cwiseAbs().maxCoeff(), kTol);
    EXPECT_NEAR(x.frame_rate_hz, y.frame_rate_hz, kTol);
    EXPECT_NEAR(x.exposure_us, y.exposure_us, kTol);
    EXPECT_EQ(x.bayer_pattern, y.bayer_pattern);
  }
}

TEST(RigYaml, RoundTripIsExact) {
  Rig rig = parseRig(join(kBase), kSource);
  rig.description = "a \"quoted\": text\\ with\ttabs\nand a second line";
  rig.volume.min_m = Vec3(-2.5, -1.1, -0.3);
  rig.volume.max_m = Vec3(2.6, 1.2, 1.0 / 3.0);
  rig.volume.exclude_under_table = false;
  // Awkward numbers: a rotation that is not a nice matrix, fractions that print long.
  CameraModel& fr = rig.cameras[1];
  fr.world_from_camera = lookAt(Vec3(-3.1 / 3, 0.1, 2.4), Vec3(0.7, -0.3, 0.1 / 7));
  fr.fx_px = 1000.0 / 3.0;
  fr.cx_px = 720.0 + 1e-9;
  fr.distortion = RadTan{-1.0 / 9, 0.05 / 7, 1e-5 / 3, -2e-5 / 3};
  fr.exposure_us = 1234.5678901234;
  fr.bayer_pattern = "GBRG";
  const Rig back = parseRig(rigToYaml(rig), "round_trip.yaml");
  expectSameRig(rig, back);
  // And again from the written text: the text itself is stable.
  EXPECT_EQ(rigToYaml(back), rigToYaml(rig));
}

TEST(RigYaml, RoundTripOfShippedRigsThroughAFile) {
  for (const char* name : {"lab_a", "lab_b"}) {
    const Rig rig = loadRig(std::string(RALLIES_SOURCE_DIR) + "/configs/" + name + ".yaml");
    const test_support::TempDir tmp("rig_round_trip");
    const auto file = tmp / (std::string(name) + ".yaml");
    saveRig(rig, file);
    expectSameRig(rig, loadRig(file));
  }
}

TEST(RigValidate, RejectsDuplicateNames) {
  Rig rig = parseRig(join(kBase), kSource);
  EXPECT_NO_THROW(validate(rig));
  rig.cameras[1].name = "ev";
  EXPECT_THROW(validate(rig), Error);
}

// ---- coverage -------------------------------------------------------------------------------

Rig oneCameraRig(const Vec3& position, const Vec3& target) {
  Rig rig;
  rig.name = "one";
  CameraModel c;
  c.name = "cam";
  c.kind = CameraKind::Frame;
  c.width_px = 1000;
  c.height_px = 1000;
  c.fx_px = c.fy_px = 500;
  c.cx_px = c.cy_px = 500;
  c.frame_rate_hz = 100;
  c.exposure_us = 100;
  c.world_from_camera = lookAt(position, target);
  rig.cameras.push_back(c);
  return rig;
}

TEST(Coverage, GridSpansTheVolumeAndSkipsUnderTheTable) {
  Rig rig = oneCameraRig(Vec3(0, -6, 1), Vec3(0, 0, 0.4));
  const Coverage cov = computeCoverage(rig, 0.1, 0);
  const Vec3 lo = rig.volume.min_m;
  const Vec3 hi = rig.volume.max_m;
  const TableGeometry table;
  Vec3 seen_lo = Vec3::Constant(1e9);
  Vec3 seen_hi = Vec3::Constant(-1e9);
  for (const auto& p : cov.points) {
    seen_lo = seen_lo.cwiseMin(p.p_m);
    seen_hi = seen_hi.cwiseMax(p.p_m);
    EXPECT_FALSE(p.p_m.z() < 0 && table.over(p.p_m.x(), p.p_m.y())) << p.p_m.transpose();
  }
  // Both faces of the volume are on the grid, and the spacing does not exceed the step.
  EXPECT_LT((seen_lo - lo).norm(), 1e-9);
  EXPECT_LT((seen_hi - hi).norm(), 1e-9);
  EXPECT_LE(cov.spacing_m.maxCoeff(), 0.1 + 1e-12);
  EXPECT_EQ(cov.size.y(), 21);  // 2.0 m in steps of exactly 0.1
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(cov.spacing_m[a] * (cov.size[a] - 1), hi[a] - lo[a], 1e-12);
  }
  rig.volume.exclude_under_table = false;
  const Coverage all = computeCoverage(rig, 0.1, 0);
  EXPECT_EQ(all.points.size(), std::size_t(all.size.prod()));
  EXPECT_GT(all.points.size(), cov.points.size());
}

TEST(Coverage, CountsMatchSees) {
  Rig rig = oneCameraRig(Vec3(0, -4, 1.5), Vec3(0, 0, 0.3));
  CameraModel ev = rig.cameras[0];
  ev.name = "ev";
  ev.kind = CameraKind::Event;
  ev.world_from_camera = lookAt(Vec3(3, 0, 1.0), Vec3(-1, 0, 0.3));
  rig.cameras.push_back(ev);
  const Coverage cov = computeCoverage(rig, 0.25, 15);
  int min_f = 99;
  int min_e = 99;
  int n3 = 0;
  int n_frame = 0;
  int n_event = 0;
  for (const auto& p : cov.points) {
    const int f = sees(rig.cameras[0], p.p_m, 15);
    const int e = sees(rig.cameras[1], p.p_m, 15);
    EXPECT_EQ(p.frame_cameras, f);
    EXPECT_EQ(p.event_cameras, e);
    min_f = std::min(min_f, f);
    min_e = std::min(min_e, e);
    n3 += f >= 3;
    n_frame += f;
    n_event += e;
  }
  EXPECT_EQ(cov.min_frame, min_f);
  EXPECT_EQ(cov.min_event, min_e);
  EXPECT_EQ(cov.share_frame_at_least_3, 0.0);
  EXPECT_EQ(cov.share_event_at_least_2, 0.0);
  // Neither camera sees everything nor nothing: the test exercises both branches.
  EXPECT_GT(n_frame, 0);
  EXPECT_LT(n_frame, int(cov.points.size()));
  EXPECT_GT(n_event, 0);
  EXPECT_LT(n_event, int(cov.points.size()));
}

TEST(Coverage, RejectsBadSteps) {
  const Rig rig = oneCameraRig(Vec3(0, -4, 1.5), Vec3(0, 0, 0.3));
  EXPECT_THROW(computeCoverage(rig, 0.0), Error);
  EXPECT_THROW(computeCoverage(rig, -0.1), Error);
  EXPECT_THROW(computeCoverage(rig, std::nan("")), Error);
  // Too many points: the message gives the play volume's size.
  EXPECT_NE(test_support::errorOf([&] {
              (void)computeCoverage(rig, 1e-4);
            }).find("m play volume; use a coarser"),
            std::string::npos);
}

// ---- shipped rigs -----------------------------------------------------------------------------

struct Shipped {
  const char* file;
  std::size_t events;
  std::size_t frames;
};

void PrintTo(const Shipped& s, std::ostream* os) {
  *os << s.file;
}

class ShippedRig : public ::testing::TestWithParam<Shipped> {};

TEST_P(ShippedRig, CamerasCoverageAndBallSize) {
  const Shipped s = GetParam();
  const Rig rig = loadRig(std::string(RALLIES_SOURCE_DIR) + "/configs/" + s.file);
  EXPECT_EQ(rig.indicesOf(CameraKind::Event).size(), s.events);
  EXPECT_EQ(rig.indicesOf(CameraKind::Frame).size(), s.frames);
  EXPECT_NO_THROW(validate(rig));
  const Coverage cov = computeCoverage(rig, 0.1, 10.0);
  EXPECT_GE(cov.min_frame, 3);
  EXPECT_EQ(cov.share_frame_at_least_3, 1.0);
  // Every point over the table, up to 1 m above it, is seen by at least two event cameras.
  const TableGeometry table;
  for (const auto& p : cov.points) {
    if (table.over(p.p_m.x(), p.p_m.y()) && p.p_m.z() >= 0 && p.p_m.z() <= 1.0) {
      EXPECT_GE(p.event_cameras, 2) << p.p_m.transpose();
    }
  }
  // A ball at the table centre is about 3 m from every event camera: 5 to 6 px in radius.
  for (std::size_t i : rig.indicesOf(CameraKind::Event)) {
    const CameraModel& c = rig.cameras[i];
    EXPECT_TRUE(sees(c, Vec3::Zero(), 10.0)) << c.name;
    const double r = apparentRadius(c, Vec3::Zero(), kBallRadiusM);
    EXPECT_GE(r, 5.0) << c.name;
    EXPECT_LE(r, 6.0) << c.name;
    EXPECT_EQ(c.width_px, 1280);
    EXPECT_EQ(c.height_px, 720);
  }
  for (std::size_t i : rig.indicesOf(CameraKind::Frame)) {
    const CameraModel& c = rig.cameras[i];
    EXPECT_EQ(c.width_px, 1440);
    EXPECT_EQ(c.height_px, 1080);
    EXPECT_EQ(c.frame_rate_hz, 200);
    EXPECT_EQ(c.bayer_pattern, "RGGB");
  }
}

INSTANTIATE_TEST_SUITE_P(
    Labs, ShippedRig, ::testing::Values(Shipped{"lab_a.yaml", 4, 14}, Shipped{"lab_b.yaml", 3, 6}),
    [](const auto& param_info) { return std::string(param_info.param.file).substr(0, 5); });

}  // namespace
}  // namespace rallies
