#pragma once
// Event-camera data: change events, trigger events and the sensor's size.
#include <cstdint>

#include "rallies/core/types.hpp"

namespace rallies {

/// One change event: time, pixel (column x, row y) and polarity (0 OFF, 1 ON).
struct Event {
  TimeUs t_us;
  std::uint16_t x, y;
  std::int16_t p;

  friend bool operator==(const Event&, const Event&) = default;
};

/// An external trigger edge seen by the event camera: time, polarity (0 falling, 1 rising) and
/// trigger channel.
struct TriggerEvent {
  TimeUs t_us;
  std::int16_t p;
  std::int16_t id;

  friend bool operator==(const TriggerEvent&, const TriggerEvent&) = default;
};

/// Size of an event camera's pixel array.
struct SensorGeometry {
  int width_px = 0, height_px = 0;

  [[nodiscard]] bool valid() const { return width_px > 0 && height_px > 0; }
  /// Whether pixel (x, y) lies on the sensor.
  [[nodiscard]] bool contains(int x, int y) const {
    return x >= 0 && y >= 0 && x < width_px && y < height_px;
  }
  friend bool operator==(const SensorGeometry&, const SensorGeometry&) = default;
};

}  // namespace rallies
