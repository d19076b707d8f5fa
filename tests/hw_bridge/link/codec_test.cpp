// SPDX-License-Identifier: MIT
// The board link's codec against independent references: CRC-32C's published check value and
// a bitwise (table-free) CRC, COBS's published examples, every frame type through the wire and
// back, and the damage the link must catch: every single-bit error, every burst up to 32 bits
// (random patterns, every position), garbage before and between frames, a lost delimiter.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <tuple>
#include <type_traits>
#include <vector>

#include "lucid/link/frames.hpp"

namespace lucid::link {
namespace {

uint32_t bitwise_crc32c(const std::vector<uint8_t>& data) {
  uint32_t c = 0xFFFFFFFFU;
  for (const uint8_t b : data) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0U ? (c >> 1U) ^ 0x82F63B78U : c >> 1U;
  }
  return c ^ 0xFFFFFFFFU;
}

TEST(Crc32c, MatchesThePublishedCheckValueAndABitwiseReference) {
  const char* check = "123456789";
  EXPECT_EQ(crc32c(reinterpret_cast<const uint8_t*>(check), 9), 0xE3069283U);
  std::mt19937 rng(7);
  for (int n = 0; n < 300; n += 7) {
    std::vector<uint8_t> data(static_cast<std::size_t>(n));
    for (auto& b : data) b = static_cast<uint8_t>(rng());
    EXPECT_EQ(crc32c(data.data(), data.size()), bitwise_crc32c(data)) << n;
  }
  // Any alignment and any split (the four-byte steps and the byte tail).
  std::vector<uint8_t> bytes(64);
  for (auto& b : bytes) b = static_cast<uint8_t>(rng());
  for (std::size_t offset = 0; offset < 4; ++offset) {
    for (std::size_t n = 0; n + offset <= bytes.size(); n += 5) {
      const std::vector<uint8_t> part(bytes.begin() + static_cast<std::ptrdiff_t>(offset),
                                      bytes.begin() + static_cast<std::ptrdiff_t>(offset + n));
      EXPECT_EQ(crc32c(bytes.data() + offset, n), bitwise_crc32c(part)) << offset << " " << n;
      for (std::size_t split = 0; split <= n; split += 3) {
        const uint32_t first = crc32c_update(crc32c_init(), bytes.data() + offset, split);
        EXPECT_EQ(crc32c_final(crc32c_update(first, bytes.data() + offset + split, n - split)), bitwise_crc32c(part));
      }
    }
  }
  // Incremental equals one pass.
  std::vector<uint8_t> data(100, 0xA5);
  const uint32_t part = crc32c_update(crc32c_init(), data.data(), 40);
  EXPECT_EQ(crc32c_final(crc32c_update(part, data.data() + 40, 60)), crc32c(data.data(), 100));
}

std::vector<uint8_t> cobs(const std::vector<uint8_t>& in) {
  std::vector<uint8_t> out(cobs_max_encoded_size(in.size()));
  out.resize(cobs_encode(in.data(), in.size(), out.data(), out.size()));
  return out;
}

TEST(Cobs, EncodesThePublishedExamplesAndDecodesThemBack) {
  // Cheshire and Baker's examples (and Wikipedia's table).
  EXPECT_EQ(cobs({0x00}), (std::vector<uint8_t>{0x01, 0x01}));
  EXPECT_EQ(cobs({0x00, 0x00}), (std::vector<uint8_t>{0x01, 0x01, 0x01}));
  EXPECT_EQ(cobs({0x11, 0x22, 0x00, 0x33}), (std::vector<uint8_t>{0x03, 0x11, 0x22, 0x02, 0x33}));
  EXPECT_EQ(cobs({0x11, 0x22, 0x33, 0x44}), (std::vector<uint8_t>{0x05, 0x11, 0x22, 0x33, 0x44}));
  EXPECT_EQ(cobs({0x11, 0x00, 0x00, 0x00}), (std::vector<uint8_t>{0x02, 0x11, 0x01, 0x01, 0x01}));
  std::vector<uint8_t> run(254);
  for (std::size_t i = 0; i < run.size(); ++i) run[i] = static_cast<uint8_t>(i + 1);
  const auto encoded = cobs(run);
  ASSERT_EQ(encoded.size(), 256U);  // 0xFF block, then an empty final block
  EXPECT_EQ(encoded.front(), 0xFF);
  EXPECT_EQ(encoded.back(), 0x01);
  std::mt19937 rng(3);
  for (int n = 0; n < 700; n += 13) {
    std::vector<uint8_t> data(static_cast<std::size_t>(n));
    for (auto& b : data) b = static_cast<uint8_t>(rng() % 4 == 0 ? 0 : rng());
    const auto e = cobs(data);
    EXPECT_EQ(std::count(e.begin(), e.end(), 0), 0);
    std::vector<uint8_t> back(data.size() + 1);
    std::size_t n_back = 0;
    ASSERT_EQ(cobs_decode(e.data(), e.size(), back.data(), back.size(), n_back), CobsStatus::kOk) << n;
    back.resize(n_back);
    EXPECT_EQ(back, data) << n;
  }
}

/// Cheshire and Baker's encoder as the paper gives it (StuffData, one byte at a time), as the
/// independent reference for the block-wise one.
std::vector<uint8_t> paper_cobs(const std::vector<uint8_t>& in) {
  std::vector<uint8_t> out(1);
  std::size_t code_at = 0;
  uint8_t code = 1;
  for (const uint8_t b : in) {
    if (b == 0U) {
      out[code_at] = code;
      code_at = out.size();
      out.push_back(0);
      code = 1;
      continue;
    }
    out.push_back(b);
    if (++code == 0xFFU) {
      out[code_at] = code;
      code_at = out.size();
      out.push_back(0);
      code = 1;
    }
  }
  out[code_at] = code;
  return out;
}

TEST(Cobs, EncodesAsThePapersByteWiseEncoderDoes) {
  // Runs of non-zero bytes around the block limit (253, 254, 255, 508, 509) and random zeros.
  std::mt19937 rng(19);
  for (const std::size_t run : {0U, 1U, 253U, 254U, 255U, 256U, 508U, 509U, 700U}) {
    for (const bool zero_after : {false, true}) {
      std::vector<uint8_t> data(run, 0x7E);
      if (zero_after) data.push_back(0);
      EXPECT_EQ(cobs(data), paper_cobs(data)) << run << " " << zero_after;
    }
  }
  for (int trial = 0; trial < 500; ++trial) {
    std::vector<uint8_t> data(rng() % 800);
    const auto zero_one_in = 1U + rng() % 300;  // from mostly zeros to long non-zero runs
    for (auto& b : data) b = rng() % zero_one_in == 0 ? 0 : static_cast<uint8_t>(1U + rng() % 255);
    ASSERT_EQ(cobs(data), paper_cobs(data)) << trial;
  }
}

TEST(Cobs, RefusesWhatIsNotCobs) {
  uint8_t out[16];
  std::size_t n = 0;
  const uint8_t overrun[] = {0x05, 0x11};
  EXPECT_EQ(cobs_decode(overrun, sizeof overrun, out, sizeof out, n), CobsStatus::kOverrun);
  const uint8_t zero[] = {0x03, 0x00, 0x11};
  EXPECT_EQ(cobs_decode(zero, sizeof zero, out, sizeof out, n), CobsStatus::kZeroInside);
  EXPECT_EQ(cobs_decode(zero, 0, out, sizeof out, n), CobsStatus::kEmpty);
  const uint8_t fine[] = {0x05, 0x11, 0x22, 0x33, 0x44};
  EXPECT_EQ(cobs_decode(fine, sizeof fine, out, 2, n), CobsStatus::kTooSmall);
  uint8_t small[2];
  const uint8_t in[] = {1, 2, 3};
  EXPECT_EQ(cobs_encode(in, sizeof in, small, sizeof small), 0U);
}

template <class P>
std::vector<uint8_t> wire(const P& p, uint32_t seq) {
  std::vector<uint8_t> out(kMaxWireSize);
  out.resize(encode_frame(p, seq, out.data(), out.size()));
  return out;
}

/// Feeds bytes; returns the statuses other than kNeedMore.
std::vector<DecodeStatus> feed(FrameDecoder& d, const std::vector<uint8_t>& bytes) {
  std::vector<DecodeStatus> out;
  for (const uint8_t b : bytes) {
    const DecodeStatus s = d.push(b);
    if (s != DecodeStatus::kNeedMore) out.push_back(s);
  }
  return out;
}

template <class P>
P through_the_wire(const P& p, uint32_t seq) {
  FrameDecoder d;
  const auto statuses = feed(d, wire(p, seq));
  EXPECT_EQ(statuses, (std::vector<DecodeStatus>{DecodeStatus::kFrame}));
  EXPECT_EQ(d.header().seq, seq);
  EXPECT_EQ(d.header().type, static_cast<uint8_t>(P::kType));
  EXPECT_EQ(d.payload_size(), wire_size<P>());
  P back{};
  EXPECT_TRUE(decode_payload(d, back));
  return back;
}

SensorBlock sensor_values() {
  SensorBlock s;
  s.x_r = 0.125F, s.xd_r = -1.5F, s.xdd_r = 3.25F, s.f_r = -80.0F, s.x_h = 0.1F, s.xd_h = -1.25F, s.xdd_h = 9.5F;
  s.f_i = 12.75F, s.valid = 0x00FF, s.fresh = 0x0F0F;
  return s;
}

void expect_same(const SensorBlock& a, const SensorBlock& b) {
  EXPECT_EQ(std::memcmp(&a.x_r, &b.x_r, sizeof(float)), 0);
  EXPECT_EQ(a.xd_r, b.xd_r);
  EXPECT_EQ(a.xdd_r, b.xdd_r);
  EXPECT_EQ(a.f_r, b.f_r);
  EXPECT_EQ(a.x_h, b.x_h);
  EXPECT_EQ(a.xd_h, b.xd_h);
  EXPECT_EQ(a.xdd_h, b.xdd_h);
  EXPECT_EQ(a.f_i, b.f_i);
  EXPECT_EQ(a.valid, b.valid);
  EXPECT_EQ(a.fresh, b.fresh);
}

TEST(Frames, EveryFrameTypeComesBackFieldForField) {
  TelemetryPayload t;
  t.stream_id = 0xDEADBEEF, t.sample_time_us = 123456789, t.sensor = sensor_values();
  t.f_i = 1.5F, t.fd_i = -2.5F, t.var_f_i = 0.25F, t.xd_r = 1, t.xdd_r = 2, t.xd_h = 3, t.xdd_h = 4;
  t.estimate_status = 0x8001, t.f_cmd = -33.5F, t.mode = 3, t.flags = 2, t.fault_bits = 0x0102, t.loop_time_us = 41;
  const auto t2 = through_the_wire(t, 0xFFFFFFFEU);
  expect_same(t2.sensor, t.sensor);
  EXPECT_EQ(t2.stream_id, t.stream_id);
  EXPECT_EQ(t2.sample_time_us, t.sample_time_us);
  EXPECT_EQ(t2.f_i, t.f_i);
  EXPECT_EQ(t2.fd_i, t.fd_i);
  EXPECT_EQ(t2.var_f_i, t.var_f_i);
  EXPECT_EQ(t2.xdd_h, t.xdd_h);
  EXPECT_EQ(t2.estimate_status, t.estimate_status);
  EXPECT_EQ(t2.f_cmd, t.f_cmd);
  EXPECT_EQ(t2.mode, t.mode);
  EXPECT_EQ(t2.flags, t.flags);
  EXPECT_EQ(t2.fault_bits, t.fault_bits);
  EXPECT_EQ(t2.loop_time_us, t.loop_time_us);

  StatusPayload s;
  s.loop_mode = 1, s.mode = 2, s.pil = 1, s.firmware_build = 77, s.config_fingerprint = 0xABCDEF01U;
  s.uptime_ms = 5, s.frames_rx = 6, s.crc_errors = 7, s.cobs_errors = 8, s.length_errors = 9, s.overruns = 10;
  s.max_loop_us = 11, s.heartbeat_misses = 12, s.heartbeat_echo_us = 0x0123456789ABCDEFULL;
  const auto s2 = through_the_wire(s, 1);
  EXPECT_EQ(s2.protocol_version, kProtocolVersion);
  EXPECT_EQ(s2.firmware_build, 77U);
  EXPECT_EQ(s2.config_fingerprint, 0xABCDEF01U);
  EXPECT_EQ(s2.overruns, 10U);
  EXPECT_EQ(s2.max_loop_us, 11);
  EXPECT_EQ(s2.heartbeat_echo_us, 0x0123456789ABCDEFULL);

  AckPayload a;
  a.acked_type = static_cast<uint8_t>(FrameType::kConfig), a.acked_seq = 99;
  a.reason = static_cast<uint8_t>(AckReason::kUnstable), a.detail = -7;
  const auto a2 = through_the_wire(a, 2);
  EXPECT_EQ(a2.acked_type, a.acked_type);
  EXPECT_EQ(a2.acked_seq, 99U);
  EXPECT_EQ(a2.reason, a.reason);
  EXPECT_EQ(a2.detail, -7);

  HeartbeatPayload h;
  h.session = 42, h.host_time_us = 1ULL << 60U;
  const auto h2 = through_the_wire(h, 3);
  EXPECT_EQ(h2.session, 42U);
  EXPECT_EQ(h2.host_time_us, 1ULL << 60U);

  RequestPayload r;
  r.session = 9, r.client_session = 10, r.action = static_cast<uint8_t>(RequestAction::kRun), r.mode = 3;
  r.f_des = 0.5F, r.kp_acc_kg = -4.5F, r.ki_acc_n_s_per_m = 300.0F, r.kp_force = 8.0F, r.kd_force_s = 0.01F;
  const auto r2 = through_the_wire(r, 4);
  EXPECT_EQ(r2.session, 9U);
  EXPECT_EQ(r2.client_session, 10U);
  EXPECT_EQ(r2.action, r.action);
  EXPECT_EQ(r2.mode, 3);
  EXPECT_EQ(r2.kp_acc_kg, -4.5F);
  EXPECT_EQ(r2.kd_force_s, 0.01F);

  ConfigPayload c;
  c.robot_mass_kg = 16.0F, c.stiffness_n_per_m = 1e4F, c.heartbeat_timeout_s = 0.02F,
  c.max_acceleration_m_per_s2 = 2e3F;
  c.loop_mode = 1, c.telemetry_decimation = 5;
  const auto c2 = through_the_wire(c, 5);
  EXPECT_EQ(c2.robot_mass_kg, 16.0F);
  EXPECT_EQ(c2.stiffness_n_per_m, 1e4F);
  EXPECT_EQ(c2.heartbeat_timeout_s, 0.02F);
  EXPECT_EQ(c2.max_acceleration_m_per_s2, 2e3F);
  EXPECT_EQ(c2.loop_mode, 1);
  EXPECT_EQ(c2.telemetry_decimation, 5);

  HostCommandPayload hc;
  hc.session = 1, hc.tick = 1000, hc.f_cmd = -12.5F;
  const auto hc2 = through_the_wire(hc, 6);
  EXPECT_EQ(hc2.tick, 1000U);
  EXPECT_EQ(hc2.f_cmd, -12.5F);

  PilSensorPayload p;
  p.tick = 17, p.sensor = sensor_values();
  const auto p2 = through_the_wire(p, 7);
  EXPECT_EQ(p2.tick, 17U);
  expect_same(p2.sensor, p.sensor);
}

/// Gives every field of a payload its own non-zero value, and reads them all back as bits.
struct Fill {
  uint32_t next = 1;
  template <class T>
  void operator()(T& v) {
    if constexpr (std::is_floating_point_v<T>) {
      v = static_cast<T>(next) * 1.25F + 0.5F;
    } else {
      v = static_cast<T>(next);
    }
    ++next;
  }
};
struct Collect {
  std::vector<uint64_t> bits;
  template <class T>
  void operator()(const T& v) {
    uint64_t b = 0;
    std::memcpy(&b, &v, sizeof v);
    bits.push_back(b);
  }
};

template <class P>
void every_field_survives() {
  P p{};
  Fill fill;
  P::visit(p, fill);
  const P back = through_the_wire(p, 77);
  Collect sent, received;
  P::visit(p, sent);
  P::visit(back, received);
  EXPECT_EQ(received.bits, sent.bits);
  std::vector<uint64_t> sorted = sent.bits;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end());  // all distinct
  EXPECT_EQ(std::count(sorted.begin(), sorted.end(), 0U), 0);
}

TEST(Frames, EveryFieldOfEveryPayloadSurvivesTheWire) {
  every_field_survives<TelemetryPayload>();
  every_field_survives<StatusPayload>();
  every_field_survives<AckPayload>();
  every_field_survives<HeartbeatPayload>();
  every_field_survives<RequestPayload>();
  every_field_survives<ConfigPayload>();
  every_field_survives<HostCommandPayload>();
  every_field_survives<PilSensorPayload>();
}

TEST(Frames, FloatsKeepTheirBitsNaNAndInfinityIncluded) {
  // The codec carries what it is given; the board refuses non-finite values, not the codec.
  HostCommandPayload hc;
  for (const float v : {std::nanf(""), INFINITY, -INFINITY, -0.0F, 1e-45F}) {
    hc.f_cmd = v;
    const auto back = through_the_wire(hc, 1);
    EXPECT_EQ(std::memcmp(&back.f_cmd, &v, sizeof v), 0);
  }
}

TEST(Frames, TheWireIsLittleEndianAsDocumented) {
  HeartbeatPayload h;
  h.session = 0x04030201U, h.host_time_us = 0x0C0B0A0908070605ULL;
  const auto w = wire(h, 0x11223344U);
  uint8_t raw[kMaxFrameSize];
  std::size_t n = 0;
  ASSERT_EQ(w.front(), 0);
  ASSERT_EQ(cobs_decode(w.data() + 1, w.size() - 2, raw, sizeof raw, n), CobsStatus::kOk);
  const std::vector<uint8_t> expected = {
      kProtocolVersion, 0x10, 12, 0, 0x44, 0x33, 0x22, 0x11, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  ASSERT_EQ(n, expected.size() + kCrcSize);
  EXPECT_EQ(std::vector<uint8_t>(raw, raw + expected.size()), expected);
  EXPECT_EQ(w.back(), 0);
  EXPECT_EQ(w.size(), wire_frame_size(wire_size<HeartbeatPayload>()));
}

/// A frame built by hand: a valid CRC over any header and payload.
std::vector<uint8_t> hand_frame(uint8_t version, uint8_t type, uint16_t length, std::size_t payload) {
  std::vector<uint8_t> raw = {
      version, type, static_cast<uint8_t>(length & 0xFFU), static_cast<uint8_t>(length >> 8U), 1, 0, 0, 0};
  raw.resize(raw.size() + payload, 0x5A);
  const uint32_t crc = crc32c(raw.data(), raw.size());
  for (int i = 0; i < 4; ++i) raw.push_back(static_cast<uint8_t>(crc >> (8 * i)));
  auto w = cobs(raw);
  w.insert(w.begin(), 0);
  w.push_back(0);
  return w;
}

TEST(Frames, APayloadOfAnotherTypeOrSizeIsNotDecoded) {
  FrameDecoder d;
  HeartbeatPayload h;
  h.session = 5;
  ASSERT_EQ(feed(d, wire(h, 1)), (std::vector<DecodeStatus>{DecodeStatus::kFrame}));
  HostCommandPayload wrong{};  // also 12 bytes, another type
  wrong.session = 77;
  EXPECT_FALSE(decode_payload(d, wrong));
  EXPECT_EQ(wrong.session, 77U);  // unchanged
  // HEARTBEAT's type with 13 payload bytes: a frame, but not a heartbeat.
  ASSERT_EQ(feed(d, hand_frame(kProtocolVersion, static_cast<uint8_t>(FrameType::kHeartbeat), 13, 13)),
            (std::vector<DecodeStatus>{DecodeStatus::kFrame}));
  HeartbeatPayload too_long{};
  EXPECT_FALSE(decode_payload(d, too_long));
}

TEST(Frames, AfterABadFrameNothingOfTheLastGoodOneIsServed) {
  FrameDecoder d;
  HeartbeatPayload h;
  h.session = 5;
  ASSERT_EQ(feed(d, wire(h, 1)), (std::vector<DecodeStatus>{DecodeStatus::kFrame}));
  EXPECT_TRUE(d.has_frame());
  auto bad = wire(h, 2);
  bad[5] ^= 0x01U;  // a payload byte: the CRC fails
  EXPECT_EQ(feed(d, bad), (std::vector<DecodeStatus>{DecodeStatus::kCrcError}));
  EXPECT_FALSE(d.has_frame());
  HeartbeatPayload out{};
  EXPECT_FALSE(decode_payload(d, out));
  EXPECT_EQ(d.header().length, 0);
}

/// Every corruption of a frame on the wire that the decoder would accept as a frame.
template <class Corrupt>
int undetected(const std::vector<uint8_t>& clean, Corrupt&& corrupt, int& trials) {
  int missed = 0;
  std::vector<uint8_t> bad = clean;
  while (corrupt(bad)) {
    ++trials;
    FrameDecoder d;
    const auto statuses = feed(d, bad);
    // The frame is followed by a clean one: whatever the damage did, the next frame decodes.
    const auto after = feed(d, clean);
    if (std::count(statuses.begin(), statuses.end(), DecodeStatus::kFrame) > 0) ++missed;
    if (after.empty() || after.back() != DecodeStatus::kFrame) ++missed;
    bad = clean;
  }
  return missed;
}

TEST(Frames, EverySingleBitErrorOnTheWireIsDetected) {
  TelemetryPayload t;
  t.sensor = sensor_values();
  t.f_cmd = 3.0F;
  const auto clean = wire(t, 1234);
  std::size_t bit = 0;
  int trials = 0;
  const int missed = undetected(
      clean,
      [&](std::vector<uint8_t>& w) {
        if (bit >= w.size() * 8) return false;
        w[bit / 8] ^= static_cast<uint8_t>(1U << (bit % 8));
        ++bit;
        return true;
      },
      trials);
  EXPECT_EQ(trials, static_cast<int>(clean.size() * 8));
  EXPECT_EQ(missed, 0);
}

/// Every (start bit, length 2..32) burst over `bits` bits, `fillings` random fillings each: the
/// first and last bit flipped, those between at random (seeded).
class Bursts {
 public:
  Bursts(std::size_t bits, int fillings) : bits_(bits), fillings_(fillings) {}
  bool next(std::vector<uint8_t>& w) {
    if (filling_ == fillings_) {
      filling_ = 0;
      ++length_;
      if (length_ > 32 || start_ + static_cast<std::size_t>(length_) > bits_) {
        length_ = 2;
        ++start_;
      }
    }
    if (start_ + static_cast<std::size_t>(length_) > bits_) return false;
    ++filling_;
    for (int k = 0; k < length_; ++k) {
      const bool flip = k == 0 || k == length_ - 1 || (rng_() & 1U) != 0U;
      const std::size_t b = start_ + static_cast<std::size_t>(k);
      if (flip) w[b / 8] ^= static_cast<uint8_t>(1U << (b % 8));
    }
    return true;
  }

 private:
  std::size_t bits_;
  int fillings_;
  std::size_t start_ = 0;
  int length_ = 2;
  int filling_ = 0;
  std::mt19937 rng_{2026};
};

TEST(Frames, BurstsUpTo32BitsOnTheWireAreDetected) {
  // On the wire (COBS bytes and delimiters): every start and length, 6 fillings each.
  ConfigPayload c;
  c.robot_mass_kg = 16.0F, c.kp_force = 8.0F, c.telemetry_decimation = 2;
  const auto clean = wire(c, 99);
  Bursts bursts(clean.size() * 8, 6);
  int trials = 0;
  const int missed = undetected(
      clean, [&](std::vector<uint8_t>& w) { return bursts.next(w); }, trials);
  const int positions = static_cast<int>(clean.size() * 8);
  EXPECT_EQ(trials, 6 * (31 * (positions - 31) + 31 * 30 / 2));  // every (start, length) that fits
  EXPECT_EQ(missed, 0);
}

TEST(Frames, SingleDoubleTripleBitErrorsAndBurstsInADecodedFrameFailTheCrc) {
  // The CRC's own guarantee, on the bytes it covers (before COBS): every single and double bit
  // error, 200 000 random triple ones, and every burst of up to 32 bits at every position.
  TelemetryPayload t;
  t.sensor = sensor_values();
  std::vector<uint8_t> raw(kMaxFrameSize);
  {
    const auto w = wire(t, 5);
    std::size_t n = 0;
    ASSERT_EQ(cobs_decode(w.data() + 1, w.size() - 2, raw.data(), raw.size(), n), CobsStatus::kOk);
    raw.resize(n);
  }
  const std::size_t bits = raw.size() * 8;
  const auto crc_ok = [&](const std::vector<uint8_t>& f) {
    WireReader r(f.data() + f.size() - kCrcSize, kCrcSize);
    return r.u32() == crc32c(f.data(), f.size() - kCrcSize);
  };
  ASSERT_TRUE(crc_ok(raw));
  const auto flip = [](std::vector<uint8_t>& f, std::size_t b) { f[b / 8] ^= static_cast<uint8_t>(1U << (b % 8)); };
  int missed = 0;
  for (std::size_t i = 0; i < bits; ++i) {
    auto f = raw;
    flip(f, i);
    missed += crc_ok(f) ? 1 : 0;
    for (std::size_t j = i + 1; j < bits; ++j) {
      auto g = f;
      flip(g, j);
      missed += crc_ok(g) ? 1 : 0;
    }
  }
  std::mt19937 rng(5);
  for (int k = 0; k < 200000; ++k) {
    auto f = raw;
    const std::size_t a = rng() % bits, b = rng() % bits, c = rng() % bits;
    if (a == b || b == c || a == c) continue;
    flip(f, a), flip(f, b), flip(f, c);
    missed += crc_ok(f) ? 1 : 0;
  }
  Bursts bursts(bits, 4);
  auto f = raw;
  while (bursts.next(f)) {
    missed += crc_ok(f) ? 1 : 0;
    f = raw;
  }
  EXPECT_EQ(missed, 0);
}

TEST(Frames, TheDecoderResynchronisesAfterGarbageAndAnOverlongRun) {
  std::mt19937 rng(11);
  HostCommandPayload hc;
  hc.f_cmd = 1.0F;
  FrameDecoder d;
  int frames = 0;
  for (int round = 0; round < 200; ++round) {
    std::vector<uint8_t> garbage(rng() % 200);
    for (auto& b : garbage) b = static_cast<uint8_t>(rng());
    feed(d, garbage);
    // Whatever the garbage left, the next frame decodes: it leads with a delimiter.
    const std::vector<uint8_t> w = wire(hc, static_cast<uint32_t>(round));
    const auto statuses = feed(d, w);
    ASSERT_FALSE(statuses.empty());
    EXPECT_EQ(statuses.back(), DecodeStatus::kFrame) << round;
    frames += statuses.back() == DecodeStatus::kFrame ? 1 : 0;
    EXPECT_EQ(d.header().seq, static_cast<uint32_t>(round));
  }
  EXPECT_EQ(frames, 200);
  // No delimiter for longer than any frame: dropped, counted, and the stream recovers.
  FrameDecoder e;
  const auto overflow = feed(e, std::vector<uint8_t>(3 * kMaxWireSize, 0x55));
  EXPECT_EQ(overflow, (std::vector<DecodeStatus>{DecodeStatus::kOverflow}));
  EXPECT_EQ(e.counters().overflows, 1U);
  EXPECT_EQ(feed(e, wire(hc, 5)), (std::vector<DecodeStatus>{DecodeStatus::kFrame}));
}

TEST(Frames, PushingASpanIsPushingItsBytesOneByOne) {
  // Frames, garbage, lost delimiters and overlong runs, fed byte by byte to one decoder and in
  // random spans to another: the same statuses, frames and counters.
  std::mt19937 rng(23);
  std::vector<uint8_t> stream;
  for (int round = 0; round < 300; ++round) {
    PilSensorPayload p;
    p.tick = static_cast<uint32_t>(round);
    p.sensor.x_r = static_cast<float>(round) * 0.25F;
    std::vector<uint8_t> w = wire(p, static_cast<uint32_t>(round));
    switch (rng() % 5) {
      case 0:
        w[1 + rng() % (w.size() - 2)] ^= static_cast<uint8_t>(1U << (rng() % 8));  // a bit error
        break;
      case 1:
        w.pop_back();  // a lost delimiter
        break;
      case 2:
        w.insert(w.begin(), kMaxWireSize + rng() % 50, 0x33);  // an overlong run
        break;
      default:
        break;
    }
    stream.insert(stream.end(), w.begin(), w.end());
    for (unsigned g = rng() % 4; g > 0; --g) stream.push_back(static_cast<uint8_t>(rng()));
  }
  for (const bool join : {false, true}) {
    FrameDecoder bytewise(join), spans(join);
    std::vector<DecodeStatus> expected, got;
    std::vector<uint32_t> expected_ticks, got_ticks;
    const auto tick_of = [](const FrameDecoder& d) {
      PilSensorPayload p;
      return decode_payload(d, p) ? p.tick : 0xFFFFFFFFU;
    };
    for (const uint8_t b : stream) {
      const DecodeStatus st = bytewise.push(b);
      if (st == DecodeStatus::kNeedMore) continue;
      expected.push_back(st);
      if (st == DecodeStatus::kFrame) expected_ticks.push_back(tick_of(bytewise));
    }
    std::size_t at = 0;
    while (at < stream.size()) {
      const std::size_t n = std::min<std::size_t>(stream.size() - at, rng() % 300);
      std::size_t taken = 0;
      const DecodeStatus st = spans.push(stream.data() + at, n, taken);
      ASSERT_LE(taken, n);
      at += taken;
      if (st == DecodeStatus::kNeedMore) {
        ASSERT_EQ(taken, n);  // only the end of the span stops it without a status
        continue;
      }
      got.push_back(st);
      if (st == DecodeStatus::kFrame) got_ticks.push_back(tick_of(spans));
    }
    EXPECT_EQ(got, expected) << join;
    EXPECT_EQ(got_ticks, expected_ticks) << join;
    EXPECT_GT(expected_ticks.size(), 100U);
    const DecodeCounters& a = bytewise.counters();
    const DecodeCounters& b = spans.counters();
    EXPECT_EQ(b.bytes, stream.size());
    EXPECT_EQ(
        std::make_tuple(a.bytes, a.frames, a.cobs_errors, a.crc_errors, a.length_errors, a.version_errors, a.overflows),
        std::make_tuple(b.bytes, b.frames, b.cobs_errors, b.crc_errors, b.length_errors, b.version_errors, b.overflows))
        << join;
    EXPECT_GT(a.overflows, 0U);
    EXPECT_GT(a.crc_errors + a.cobs_errors, 0U);
  }
}

TEST(Frames, JoiningAStreamMidFrameDropsThePartWithoutAnError) {
  HeartbeatPayload h;
  h.session = 7;
  uint8_t wire[kMaxWireSize];
  const std::size_t n = encode_frame(h, 1, wire, sizeof wire);
  for (const bool join : {true, false}) {
    FrameDecoder d(join);
    int frames = 0;
    for (std::size_t i = n / 2; i < n; ++i) frames += d.push(wire[i]) == DecodeStatus::kFrame ? 1 : 0;  // the tail
    for (std::size_t i = 0; i < n; ++i) frames += d.push(wire[i]) == DecodeStatus::kFrame ? 1 : 0;      // a whole one
    EXPECT_EQ(frames, 1) << join;
    const DecodeCounters& c = d.counters();
    EXPECT_EQ(c.cobs_errors + c.crc_errors + c.length_errors, join ? 0U : 1U) << join;
  }
}

TEST(Frames, AnotherProtocolVersionOrALengthThatLiesIsRefused) {
  FrameDecoder d;
  const auto heartbeat = static_cast<uint8_t>(FrameType::kHeartbeat);
  EXPECT_EQ(feed(d, hand_frame(kProtocolVersion + 1, heartbeat, 12, 12)),
            (std::vector<DecodeStatus>{DecodeStatus::kBadVersion}));
  EXPECT_EQ(feed(d, hand_frame(kProtocolVersion, heartbeat, 12, 13)),
            (std::vector<DecodeStatus>{DecodeStatus::kBadLength}));
  EXPECT_EQ(feed(d, hand_frame(kProtocolVersion, heartbeat, 12, 12)),
            (std::vector<DecodeStatus>{DecodeStatus::kFrame}));
  EXPECT_EQ(d.counters().version_errors, 1U);
  EXPECT_EQ(d.counters().length_errors, 1U);
  EXPECT_EQ(d.counters().frames, 1U);
}

}  // namespace
}  // namespace lucid::link
