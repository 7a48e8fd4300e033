// Fault specs: what parses, what is refused with a message naming the item, and the
// periodic schedule.
#include <gtest/gtest.h>

#include "lapnav/sim/faults.hpp"

using lapnav::sim::parse_fault_spec;

TEST(FaultSpec, ParsesEveryKind) {
  auto f = parse_fault_spec(
      "crc=0.02,garbage=0.01,drop=0.5,late=0,error=1,jump=0.03,missing=2:0.5,oov=3:0.4,partial=5:1,unplug=4:1,nosrom="
      "0B,notool=0C");
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_DOUBLE_EQ(f.value().crc, 0.02);
  EXPECT_DOUBLE_EQ(f.value().drop, 0.5);
  EXPECT_DOUBLE_EQ(f.value().error, 1.0);
  EXPECT_DOUBLE_EQ(f.value().jump, 0.03);
  EXPECT_DOUBLE_EQ(f.value().missing->period_s, 2.0);
  EXPECT_DOUBLE_EQ(f.value().unplug->duration_s, 1.0);
  EXPECT_EQ(*f.value().no_srom_handle, 0x0Bu);
  EXPECT_EQ(*f.value().no_tool_handle, 0x0Cu);
  EXPECT_TRUE(f.value().any());
  auto empty = parse_fault_spec("");
  ASSERT_TRUE(empty);
  EXPECT_FALSE(empty.value().any());
}

TEST(FaultSpec, RefusesGarbageNamingTheItem) {
  for (const char* bad : {"crc", "crc=2", "crc=-0.1", "crc=x", "crc=nan", "missing=2", "missing=1:2", "missing=0:0",
                          "nosrom=ABC", "nosrom=G1", "teleport=1", "crc=0.1,,drop=0.1"}) {
    auto f = parse_fault_spec(bad);
    ASSERT_FALSE(f) << bad;
    EXPECT_EQ(f.error().message.rfind("--faults: '", 0), 0u) << f.error().message;
  }
}

TEST(FaultSpec, PeriodicFaultsAreActiveAtTheEndOfEachPeriod) {
  const lapnav::sim::Periodic p{2.0, 0.5};
  EXPECT_FALSE(p.active(-1.0));
  EXPECT_FALSE(p.active(0.0));
  EXPECT_FALSE(p.active(1.49));
  EXPECT_TRUE(p.active(1.51));
  EXPECT_TRUE(p.active(3.9));
  EXPECT_FALSE(p.active(4.1));
}

TEST(FaultSpec, BirdEmulatorRefusesFaultsItDoesNotModel) {
  EXPECT_TRUE(lapnav::sim::check_bird_faults(parse_fault_spec("garbage=0.1,drop=0.1,unplug=1:1").value()));
  EXPECT_FALSE(lapnav::sim::check_bird_faults(parse_fault_spec("jump=0.1").value()));
  const auto s = lapnav::sim::check_bird_faults(parse_fault_spec("drop=0.1,crc=0.1,missing=2:1").value());
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("crc, missing"), std::string::npos);
}
