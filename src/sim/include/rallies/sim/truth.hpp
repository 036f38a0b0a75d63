#pragma once
// The exact truth of a simulated recording, as DIR/truth.h5 stores it (sim::writeRecording): the
// ball's state at 1 kHz, interpolated linearly in between, and the list of contacts.
#include <filesystem>
#include <vector>

#include "rallies/core/types.hpp"
#include "rallies/io/hdf5_tables.hpp"
#include "rallies/physics/ball.hpp"
#include "rallies/physics/propagator.hpp"

namespace rallies::sim {

/// The truth "ball" table: columns t_us, x_m..z_m, vx_mps..vz_mps, wx_radps..wz_radps.
class TruthBall {
 public:
  /// Throws Error naming the missing column, or when the table has fewer than two rows.
  explicit TruthBall(io::Table ball);
  /// Reads DIR/truth.h5; throws Error naming the file when it or its "ball" table is missing.
  static TruthBall read(const std::filesystem::path& recording);

  [[nodiscard]] bool covers(TimeUs t) const;
  /// The state at t, interpolated linearly between the two nearest rows (held at the ends).
  [[nodiscard]] physics::BallState at(TimeUs t) const;
  [[nodiscard]] std::size_t rows() const { return t_.rows(); }
  [[nodiscard]] TimeUs time(std::size_t row) const;

 private:
  io::Table t_;
  std::size_t ct_, cx_, cv_, cw_;
};

/// One row of the truth "contacts" table.
struct TruthContact {
  TimeUs t_us = 0;
  physics::ContactType type = physics::ContactType::Table;
  Vec3 p_m = Vec3::Zero();  ///< ball centre at the contact
  Vec3 v_in_mps = Vec3::Zero();
  Vec3 v_out_mps = Vec3::Zero();
};
/// Reads DIR/truth.h5 "contacts", in time order; throws Error naming the file when it is missing
/// or holds an unknown contact type.
std::vector<TruthContact> readTruthContacts(const std::filesystem::path& recording);

}  // namespace rallies::sim
