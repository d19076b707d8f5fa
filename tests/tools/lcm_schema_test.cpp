// SPDX-License-Identifier: MIT
// The schema reader against lcm-gen, the independent reference: every embedded type's
// fingerprint equals the generated getHash(), and messages encoded by the generated C++ code
// decode field for field. Damaged messages and bad .lcm text get messages that say where.
#include "lucid/tools/lcm_schema.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/bridge_status_t.hpp>
#include <lucid/controller_request_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/estimator_request_t.hpp>
#include <lucid/estimator_status_t.hpp>
#include <lucid/run_info_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>
#include <vector>

#include "lucid/tools/lcm_log.hpp"

namespace lucid::tools {
namespace {

template <class Msg>
std::vector<uint8_t> encode(const Msg& m) {
  std::vector<uint8_t> buf(static_cast<std::size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return buf;
}

template <class Msg>
void expect_fingerprint(const char* name) {
  const LcmStruct* t = LcmTypeRegistry::embedded().by_name(name);
  ASSERT_NE(t, nullptr) << name;
  EXPECT_EQ(static_cast<uint64_t>(t->fingerprint), static_cast<uint64_t>(Msg::getHash())) << name;
  const Msg m{};
  const auto buf = encode(m);
  EXPECT_EQ(message_fingerprint(buf.data(), buf.size()), t->fingerprint);
}

TEST(LcmSchema, FingerprintsEqualLcmGen) {
  EXPECT_EQ(LcmTypeRegistry::embedded().types().size(), 10U);
  expect_fingerprint<estimator_request_t>("lucid.estimator_request_t");
  expect_fingerprint<estimator_status_t>("lucid.estimator_status_t");
  expect_fingerprint<bridge_status_t>("lucid.bridge_status_t");
  expect_fingerprint<sensor_sample_t>("lucid.sensor_sample_t");
  expect_fingerprint<estimate_t>("lucid.estimate_t");
  expect_fingerprint<actuator_cmd_t>("lucid.actuator_cmd_t");
  expect_fingerprint<sim_truth_t>("lucid.sim_truth_t");
  expect_fingerprint<controller_status_t>("lucid.controller_status_t");
  expect_fingerprint<controller_request_t>("lucid.controller_request_t");
  expect_fingerprint<run_info_t>("run_info_t");
  for (const auto& [channel, type] : lucid_channel_types()) {
    EXPECT_NE(LcmTypeRegistry::embedded().by_name(type), nullptr) << channel;
  }
}

TEST(LcmSchema, RequestsThatChangeWhatDrivesTheRobotAreCommandTypes) {
  // A replay withholds these unless --allow-commands: a log never re-sends a tare or an arm.
  const auto& reg = LcmTypeRegistry::embedded();
  for (const char* name : {"lucid.actuator_cmd_t", "lucid.controller_request_t", "lucid.estimator_request_t"}) {
    ASSERT_NE(reg.by_name(name), nullptr) << name;
    EXPECT_TRUE(is_command_type(*reg.by_name(name))) << name;
  }
  for (const char* name : {"lucid.estimator_status_t", "lucid.estimate_t", "lucid.controller_status_t"}) {
    ASSERT_NE(reg.by_name(name), nullptr) << name;
    EXPECT_FALSE(is_command_type(*reg.by_name(name))) << name;
  }
}

double field(const LcmStruct& t, const LcmMessage& m, const char* name, std::size_t i = 0) {
  const int idx = t.field_index(name);
  EXPECT_GE(idx, 0) << name;
  return m[static_cast<std::size_t>(idx)].as_double(i);
}

TEST(LcmSchema, DecodesWhatTheGeneratedCodeEncodes) {
  estimate_t e{};
  e.utime = 1765500000123456;
  e.seq = -7;
  e.f_i = -12.25;
  e.var_f_i = 1e-300;
  e.xd_h = std::nan("");
  e.model = estimate_t::MODEL_AGNOSTIC;
  e.state_len = 4;
  for (int i = 0; i < 12; ++i) e.state[i] = 0.5 * i - 1.0;
  e.status = estimate_t::STATUS_GATED_OUTLIER | estimate_t::STATUS_DIVERGED;
  const auto buf = encode(e);
  const LcmStruct& t = *LcmTypeRegistry::embedded().by_name("estimate_t");
  LcmMessage m;
  std::string error;
  ASSERT_TRUE(decode(t, buf.data(), buf.size(), m, error)) << error;
  EXPECT_EQ(m[static_cast<std::size_t>(t.field_index("utime"))].integer.at(0), e.utime);
  EXPECT_EQ(field(t, m, "seq"), -7.0);
  EXPECT_EQ(field(t, m, "f_i"), -12.25);
  EXPECT_EQ(field(t, m, "var_f_i"), 1e-300);
  EXPECT_TRUE(std::isnan(field(t, m, "xd_h")));
  EXPECT_EQ(field(t, m, "model"), 2.0);
  EXPECT_EQ(m[static_cast<std::size_t>(t.field_index("state"))].real.size(), 12U);
  EXPECT_EQ(field(t, m, "state", 11), 4.5);
  EXPECT_EQ(field(t, m, "status"), 6.0);

  run_info_t r{};
  r.tool = "lucid record";
  r.config_toml = "[robot]\nmass_kg = 2.0\n";
  r.num_types = 2;
  r.type_names = {"a", ""};
  r.type_fingerprints = {-1, 0x7fffffffffffffffLL};
  const auto rb = encode(r);
  const LcmStruct& rt = *LcmTypeRegistry::embedded().by_name("run_info_t");
  ASSERT_TRUE(decode(rt, rb.data(), rb.size(), m, error)) << error;
  EXPECT_EQ(m[static_cast<std::size_t>(rt.field_index("config_toml"))].text.at(0), r.config_toml);
  EXPECT_EQ(m[static_cast<std::size_t>(rt.field_index("type_names"))].text, r.type_names);
  EXPECT_EQ(m[static_cast<std::size_t>(rt.field_index("type_fingerprints"))].integer, r.type_fingerprints);

  controller_status_t s{};
  s.degraded = true;
  s.refusal_text = "fault latched";
  s.mode = -3;
  const auto sb = encode(s);
  const LcmStruct& st = *LcmTypeRegistry::embedded().by_name("controller_status_t");
  ASSERT_TRUE(decode(st, sb.data(), sb.size(), m, error)) << error;
  EXPECT_EQ(field(st, m, "degraded"), 1.0);
  EXPECT_EQ(field(st, m, "mode"), -3.0);
  EXPECT_EQ(m[static_cast<std::size_t>(st.field_index("refusal_text"))].text.at(0), "fault latched");
}

TEST(LcmSchema, DamagedMessagesSayWhatIsWrong) {
  const LcmStruct& t = *LcmTypeRegistry::embedded().by_name("sensor_sample_t");
  const LcmStruct& rt = *LcmTypeRegistry::embedded().by_name("run_info_t");
  auto buf = encode(sensor_sample_t{});
  LcmMessage m;
  std::string error;
  // Another type's message.
  const auto other = encode(sim_truth_t{});
  EXPECT_FALSE(decode(t, other.data(), other.size(), m, error));
  EXPECT_NE(error.find("is not lucid.sensor_sample_t's"), std::string::npos) << error;
  // Cut short.
  error.clear();
  EXPECT_FALSE(decode(t, buf.data(), buf.size() - 3, m, error));
  EXPECT_NE(error.find("cut short in field drive"), std::string::npos) << error;
  // Bytes left over.
  buf.push_back(0);
  error.clear();
  EXPECT_FALSE(decode(t, buf.data(), buf.size(), m, error));
  EXPECT_NE(error.find("1 bytes left over"), std::string::npos) << error;
  // Too short for a fingerprint.
  error.clear();
  EXPECT_FALSE(decode(t, buf.data(), 5, m, error));
  EXPECT_NE(error.find("shorter than its 8-byte fingerprint"), std::string::npos) << error;
  // An impossible variable length (num_types = -1) and a string longer than the message.
  run_info_t r{};
  auto rb = encode(r);
  const std::size_t num_types_at = rb.size() - 4;  // the last field before the (empty) arrays
  for (std::size_t i = 0; i < 4; ++i) rb[num_types_at + i] = 0xFF;
  error.clear();
  EXPECT_FALSE(decode(rt, rb.data(), rb.size(), m, error));
  EXPECT_NE(error.find("array length -1 (from num_types)"), std::string::npos) << error;
  auto rb2 = encode(r);
  rb2[8 + 8 + 3] = 0x7F;  // the length of `tool`
  error.clear();
  EXPECT_FALSE(decode(rt, rb2.data(), rb2.size(), m, error));
  EXPECT_NE(error.find("string length 127"), std::string::npos) << error;
}

TEST(LcmSchema, BadLcmTextNamesTheLine) {
  const auto fails_with = [](const std::string& text, const std::string& what) {
    try {
      (void)parse_lcm(text, "x.lcm");
      ADD_FAILURE() << "no error for: " << text;
    } catch (const LcmSchemaError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  fails_with("struct a {\n  other_t b;\n}", "x.lcm:2: member type 'other_t' of a: only primitive types");
  fails_with("struct a {\n double v[n];\n}", "x.lcm:2: array size 'n' of v is not an earlier member");
  fails_with("struct a {\n double v[2x];\n}", "array size '2x' is not a number");
  fails_with("/* never closed\nstruct a {}", "x.lcm:1: unclosed comment");
  fails_with("struct a {\n double v;\n double v;\n}", "x.lcm:3: member 'v' of a is declared twice");
  fails_with("struct a {\n double v\n}", "x.lcm:3: expected ';', found '}'");
}

TEST(LcmSchema, ParsesConstantsCommentsAndMultiDimensionalArrays) {
  const auto types = parse_lcm(
      "package p; /* c */ struct a { // x\n int32_t n; const int8_t K = 1, L = 2; double m[3][n]; string s; }",
      "y.lcm");
  ASSERT_EQ(types.size(), 1U);
  EXPECT_EQ(types[0].full_name(), "p.a");
  ASSERT_EQ(types[0].fields.size(), 3U);
  EXPECT_EQ(types[0].fields[1].dims.size(), 2U);
  EXPECT_FALSE(types[0].fields[1].fixed_size());
  LcmTypeRegistry r;
  r.add(types[0]);
  EXPECT_THROW(r.add(types[0]), LcmSchemaError);  // same members: indistinguishable in a log
}

TEST(LogWriter, WritesWhatTheReaderAndLcmRead) {
  const std::string path = ::testing::TempDir() + "/writer.lcmlog";
  {
    LogWriter w(path);
    sensor_sample_t s{};
    for (int k = 0; k < 3; ++k) {
      s.seq = k;
      w.write_message(100 + k, "SENSOR", s);
    }
    w.close();
    EXPECT_EQ(w.events(), 3);
  }
  LogReader r(path);
  LogEvent ev;
  int n = 0;
  while (r.next(ev)) {
    EXPECT_EQ(ev.timestamp_us, 100 + n);
    EXPECT_EQ(ev.channel, "SENSOR");
    sensor_sample_t s{};
    ASSERT_GE(s.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())), 0);
    EXPECT_EQ(s.seq, n);
    ++n;
  }
  EXPECT_EQ(n, 3);
  EXPECT_TRUE(r.problems().empty());
  EXPECT_THROW(LogWriter("/nonexistent-dir/x.lcmlog"), std::runtime_error);
}

}  // namespace
}  // namespace lucid::tools
