// The plain event types: sizes (they are stored by the billion) and the geometry helpers.
#include <gtest/gtest.h>

#include <type_traits>

#include "rallies/core/event.hpp"

namespace rallies {
namespace {

TEST(Event, PlainAndSmall) {
  static_assert(std::is_trivially_copyable_v<Event>);
  static_assert(std::is_trivially_copyable_v<TriggerEvent>);
  static_assert(std::is_aggregate_v<Event>);
  EXPECT_EQ(sizeof(Event), 16u);
  EXPECT_EQ(sizeof(TriggerEvent), 16u);
  const Event e{123, 4, 5, 1};
  EXPECT_EQ(e, (Event{123, 4, 5, 1}));
  EXPECT_NE(e, (Event{123, 4, 5, 0}));
}

TEST(SensorGeometry, Contains) {
  const SensorGeometry g{1280, 720};
  EXPECT_TRUE(g.valid());
  EXPECT_FALSE(SensorGeometry{}.valid());
  EXPECT_TRUE(g.contains(0, 0));
  EXPECT_TRUE(g.contains(1279, 719));
  EXPECT_FALSE(g.contains(1280, 0));
  EXPECT_FALSE(g.contains(0, 720));
  EXPECT_FALSE(g.contains(-1, 5));
}

}  // namespace
}  // namespace rallies
