// Reader of measured flights (SpinDOE format): frame conversion, malformed input, the real set.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "rallies/io/flights.hpp"
#include "rallies/test_support/error_of.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::io {
namespace {

namespace fs = std::filesystem;
using test_support::errorOf;

class FlightFiles : public ::testing::Test {
 protected:
  void write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  test_support::TempDir tmp_{"flights"};
  fs::path dir_ = tmp_.path();
};

TEST_F(FlightFiles, ReadsAndConvertsToTheWorldFrame) {
  write("index.csv", "traj_file,x_spin,y_spin,z_spin\n3,10,20,30\n");
  write("003.csv", "0.000;0.1;0.9;0.3\n0.007;0.11;0.85;0.31\n0.007;0.12;0.80;0.32\n");
  const auto flights = readSpinDoeTrajectories(dir_);
  ASSERT_EQ(flights.size(), 1u);
  const auto& f = flights[0];
  EXPECT_EQ(f.id, "003");
  ASSERT_EQ(f.t_s.size(), 3u);  // a repeated time stamp is kept, not dropped
  // (x, y, z)_world = (y, -x, z)_spindoe
  EXPECT_EQ(f.p_m[0], Vec3(0.9, -0.1, 0.3));
  EXPECT_EQ(f.spin_radps, Vec3(20, -10, 30));
  EXPECT_TRUE(f.has_spin);
}

TEST_F(FlightFiles, MaxFlightsReadsOnlyTheFirstListed) {
  // Only 001 and 004 exist: a folder cut down to the first two flights still reads with 2.
  write("index.csv", "traj_file,x_spin,y_spin,z_spin\n1,0,0,0\n4,1,2,3\n7,0,0,0\nbad line\n");
  write("001.csv", "0.000;0.1;0.9;0.3\n0.007;0.11;0.85;0.31\n");
  write("004.csv", "0.000;0.2;0.9;0.3\n0.007;0.21;0.85;0.31\n");
  const auto two = readSpinDoeTrajectories(dir_, 2);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0].id, "001");
  EXPECT_EQ(two[1].id, "004");
  EXPECT_EQ(two[1].spin_radps, Vec3(2, -1, 3));
  const std::string e = errorOf([&] { (void)readSpinDoeTrajectories(dir_, 3); });
  EXPECT_NE(e.find("007.csv"), std::string::npos) << e;
  EXPECT_NE(errorOf([&] { (void)readSpinDoeTrajectories(dir_); }).find("007.csv"),
            std::string::npos);
}

TEST_F(FlightFiles, ErrorsNameTheFileAndLine) {
  write("index.csv", "traj_file,x_spin,y_spin,z_spin\n1,1,2,3\n");
  write("001.csv", "0.000;0.1;0.9;0.3\n0.007;0.11;oops;0.31\n");
  std::string e = errorOf([&] { (void)readSpinDoeTrajectories(dir_); });
  EXPECT_NE(e.find("001.csv:2"), std::string::npos) << e;
  EXPECT_NE(e.find("oops"), std::string::npos) << e;

  write("001.csv", "0.000;0.1;0.9;0.3\n0.007;0.11;0.31\n");
  e = errorOf([&] { (void)readSpinDoeTrajectories(dir_); });
  EXPECT_NE(e.find("expected 't;x;y;z'"), std::string::npos) << e;

  write("001.csv", "0.010;0.1;0.9;0.3\n0.007;0.11;0.8;0.31\n");
  e = errorOf([&] { (void)readSpinDoeTrajectories(dir_); });
  EXPECT_NE(e.find("time goes backwards"), std::string::npos) << e;

  // One sample 5 s early: a damaged time, named (it had left the flight out as too short).
  write("001.csv", "-5.000;0.1;0.9;0.3\n0.007;0.11;0.8;0.31\n0.014;0.12;0.7;0.31\n");
  e = errorOf([&] { (void)readSpinDoeTrajectories(dir_); });
  EXPECT_NE(e.find("001.csv:2: time 0.007 s comes 5.01 s after the previous sample"),
            std::string::npos)
      << e;

  write("001.csv", "0.010;0.1;0.9;nan\n0.017;0.11;0.8;0.31\n");
  e = errorOf([&] { (void)readSpinDoeTrajectories(dir_); });
  EXPECT_NE(e.find("expected a number"), std::string::npos) << e;

  write("index.csv", "traj_file,x_spin,y_spin,z_spin\n2,1,2,3\n");
  e = errorOf([&] { (void)readSpinDoeTrajectories(dir_); });
  EXPECT_NE(e.find("002.csv"), std::string::npos) << e;

  // Values no lab records, a trajectory listed twice, a folder for a flight file.
  write("001.csv", "0.010;0.1;1e300;0.3\n0.017;0.11;0.8;0.31\n");
  write("index.csv", "traj_file,x_spin,y_spin,z_spin\n1,1,2,3\n");
  e = errorOf([&] { (void)readSpinDoeTrajectories(dir_); });
  EXPECT_NE(e.find("001.csv:1: position"), std::string::npos) << e;
  write("001.csv", "0.010;0.1;0.9;0.3\n0.017;0.11;0.8;0.31\n");
  write("index.csv", "traj_file,x_spin,y_spin,z_spin\n1,1e300,2,3\n");
  e = errorOf([&] { (void)readSpinDoeTrajectories(dir_); });
  EXPECT_NE(e.find("index.csv:2: spin"), std::string::npos) << e;
  write("index.csv", "traj_file,x_spin,y_spin,z_spin\n1,1,2,3\n1,1,2,3\n");
  e = errorOf([&] { (void)readSpinDoeTrajectories(dir_); });
  EXPECT_NE(e.find("index.csv:3: trajectory 1 is listed twice (also on line 2)"), std::string::npos)
      << e;
  fs::create_directory(dir_ / "004.csv");
  write("index.csv", "traj_file,x_spin,y_spin,z_spin\n4,1,2,3\n");
  e = errorOf([&] { (void)readSpinDoeTrajectories(dir_); });
  EXPECT_NE(e.find("cannot read flight file"), std::string::npos) << e;

  write("index.csv", "file,a,b,c\n");
  e = errorOf([&] { (void)readSpinDoeTrajectories(dir_); });
  EXPECT_NE(e.find("expected header"), std::string::npos) << e;

  e = errorOf([&] { (void)readSpinDoeTrajectories(dir_ / "missing"); });
  EXPECT_NE(e.find("cannot read"), std::string::npos) << e;
}

TEST(RealFlights, TheSharedSetReads) {
  const fs::path dir = fs::path(RALLIES_SHARED_DIR) / "data/real/spindoe-trajectories";
  if (!fs::exists(dir / "index.csv")) GTEST_SKIP() << "real data not found at " << dir;
  const auto flights = readSpinDoeTrajectories(dir);
  EXPECT_EQ(flights.size(), 112u);
  for (const auto& f : flights) {
    EXPECT_GE(f.t_s.size(), 20u) << f.id;
    EXPECT_TRUE(f.has_spin);
    for (std::size_t i = 1; i < f.t_s.size(); ++i) EXPECT_GE(f.t_s[i], f.t_s[i - 1]);
  }
}

}  // namespace
}  // namespace rallies::io
