// SPDX-License-Identifier: MIT
// lucid-fw-pil-replay: the processor-in-the-loop check. Replays the bytes a PIL run sent to the
// board (lucid-hw-bridge --capture DIR: host_to_board.bin) through the host float build of the
// same board code (BoardRunner + BoardLoop<float> + PilIo, lockstep), and compares what it sends
// with what the firmware sent (board_to_host.bin): every TELEMETRY frame (its seq and every
// field but loop_time_us, a measurement) and every ACK, bit for bit. Prints the firmware's
// tick cost from its last STATUS. Exit 0: equal; 1: a difference (the first is printed);
// 2: bad input.
//   lucid-fw-pil-replay DIR
// Built with the firmware's float flags (-ffp-contract=off, no SSE vectorisation in Eigen).

#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "lucid/board/board_runner.hpp"
#include "lucid/board/pil_io.hpp"

namespace {

namespace board = lucid::board;
namespace link = lucid::link;

constexpr uint32_t kPeriodUs = 200;
constexpr uint32_t kCyclesPerPeriod = 33600;

struct HostPlatform {
  void start_tx() {}
  uint32_t cycles() { return 0; }
  uint8_t cycle_source() { return 0; }
};

std::vector<uint8_t> read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "lucid-fw-pil-replay: cannot read %s\n", path.c_str());
    std::exit(2);
  }
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

struct Frames {
  std::vector<std::pair<uint32_t, link::TelemetryPayload>> telemetry;
  std::vector<link::AckPayload> acks;
  std::vector<link::StatusPayload> status;
};

void decode_into(const uint8_t* bytes, std::size_t n, link::FrameDecoder& d, Frames& out) {
  for (std::size_t i = 0; i < n; ++i) {
    if (d.push(bytes[i]) != link::DecodeStatus::kFrame) continue;
    link::TelemetryPayload t{};
    link::AckPayload a{};
    link::StatusPayload s{};
    if (link::decode_payload(d, t)) {
      t.loop_time_us = 0;  // measured, not computed
      out.telemetry.emplace_back(d.header().seq, t);
    } else if (link::decode_payload(d, a)) {
      out.acks.push_back(a);
    } else if (link::decode_payload(d, s)) {
      out.status.push_back(s);
    }
  }
}

template <class P>
bool same_bytes(const P& a, const P& b) {
  uint8_t wa[link::kMaxWireSize];
  uint8_t wb[link::kMaxWireSize];
  const std::size_t na = link::encode_frame(a, 0, wa, sizeof wa);
  const std::size_t nb = link::encode_frame(b, 0, wb, sizeof wb);
  return na == nb && std::memcmp(wa, wb, na) == 0;
}

void print_telemetry(const char* who, uint32_t seq, const link::TelemetryPayload& t) {
  std::printf("  %-8s seq %" PRIu32 " pil_tick %" PRIu32 " f_i %.9g var %.9g f_cmd %.9g mode %u flags %u status %u\n",
              who, seq, t.pil_tick, static_cast<double>(t.f_i), static_cast<double>(t.var_f_i),
              static_cast<double>(t.f_cmd), t.mode, t.flags, t.estimate_status);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: lucid-fw-pil-replay DIR (lucid-hw-bridge --capture DIR of a PIL run)\n");
    return 2;
  }
  const std::string dir = argv[1];
  const std::vector<uint8_t> host_to_board = read_all(dir + "/host_to_board.bin");
  const std::vector<uint8_t> board_to_host = read_all(dir + "/board_to_host.bin");

  Frames firmware;
  link::FrameDecoder fw_decoder{/*join_mid_stream=*/true};
  decode_into(board_to_host.data(), board_to_host.size(), fw_decoder, firmware);
  if (firmware.status.empty()) {
    std::fprintf(stderr, "lucid-fw-pil-replay: the firmware sent no STATUS in %s/board_to_host.bin\n", dir.c_str());
    return 2;
  }
  const link::StatusPayload& first = firmware.status.front();
  const link::StatusPayload& last = firmware.status.back();
  if (first.pil != 1U) {
    std::fprintf(stderr, "lucid-fw-pil-replay: the board is not a processor-in-the-loop build (STATUS pil 0)\n");
    return 2;
  }

  // The same board, on the host: identity from the firmware's own STATUS.
  board::Identity id{};
  id.firmware_build = first.firmware_build;
  id.stream_id = first.stream_id;
  id.loop_rate_hz = 5000.0F;
  id.pil = true;
  static board::BoardLoop<float> loop(id);
  static board::ByteRing<1024> rx;
  static board::ByteRing<4096> tx;
  board::PilIo<HostPlatform> io{};
  board::BoardRunner<board::PilIo<HostPlatform>, 1024, 4096> runner(loop, io, rx, tx, kPeriodUs, kCyclesPerPeriod,
                                                                    board::Clocking::kLockstep);
  Frames host;
  link::FrameDecoder host_decoder{/*join_mid_stream=*/false};
  std::size_t fed = 0;
  uint32_t real_us = 0;
  for (;;) {
    fed += rx.push(host_to_board.data() + fed, host_to_board.size() - fed);
    real_us += kPeriodUs;
    const auto r = runner.on_timer(real_us);
    const uint8_t* bytes = nullptr;
    for (std::size_t n = tx.peek(bytes); n > 0; n = tx.peek(bytes)) {
      decode_into(bytes, n, host_decoder, host);
      tx.consume(n);
    }
    if (!r.ticked && fed == host_to_board.size() && !loop.pil_pending()) {
      if (rx.empty()) break;
      // Bytes left but no sample among them (the stream's tail): let them be handled once more.
      (void)runner.on_timer(real_us);
      if (rx.empty() || !loop.pil_pending()) break;
    }
  }

  // Every TELEMETRY both sent, in order.
  const std::size_t n_fw = firmware.telemetry.size();
  const std::size_t n_host = host.telemetry.size();
  const std::size_t common = n_fw < n_host ? n_fw : n_host;
  std::printf("lucid-fw-pil-replay: %zu host->board bytes; TELEMETRY firmware %zu, host replay %zu; ACK %zu / %zu\n",
              host_to_board.size(), n_fw, n_host, firmware.acks.size(), host.acks.size());
  int rc = 0;
  if (last.pil_host_silent != 0U) {
    std::printf(
        "FAIL: the board found the host silent %u time(s) during the run (the bridge or QEMU held up for "
        "longer than the heartbeat timeout): its free-running ticks are not in the replay\n",
        last.pil_host_silent);
    rc = 1;
  }
  for (std::size_t i = 0; rc == 0 && i < common; ++i) {
    const auto& [seq_fw, t_fw] = firmware.telemetry[i];
    const auto& [seq_host, t_host] = host.telemetry[i];
    if (seq_fw != seq_host || !same_bytes(t_fw, t_host)) {
      std::printf("FAIL: TELEMETRY %zu differs:\n", i);
      print_telemetry("firmware", seq_fw, t_fw);
      print_telemetry("host", seq_host, t_host);
      rc = 1;
      break;
    }
  }
  const std::size_t common_acks = firmware.acks.size() < host.acks.size() ? firmware.acks.size() : host.acks.size();
  for (std::size_t i = 0; rc == 0 && i < common_acks; ++i) {
    if (!same_bytes(firmware.acks[i], host.acks[i])) {
      std::printf("FAIL: ACK %zu differs: firmware type %u seq %" PRIu32 " reason %u, host type %u seq %" PRIu32
                  " reason %u\n",
                  i, firmware.acks[i].acked_type, firmware.acks[i].acked_seq, firmware.acks[i].reason,
                  host.acks[i].acked_type, host.acks[i].acked_seq, host.acks[i].reason);
      rc = 1;
    }
  }
  if (rc == 0 && (n_host == 0 || common == 0)) {
    std::printf("FAIL: nothing to compare (TELEMETRY firmware %zu, replay %zu)\n", n_fw, n_host);
    rc = 1;
  }
  if (rc == 0 && firmware.acks.size() != host.acks.size()) {
    std::printf("FAIL: the firmware sent %zu ACKs, the replay %zu\n", firmware.acks.size(), host.acks.size());
    rc = 1;
  }
  // The bridge stops reading before the board stops: the firmware's last frames may be missing
  // from the capture, never the host's.
  constexpr std::size_t kTail = 200;
  if (rc == 0 && n_fw + kTail < n_host) {
    std::printf("FAIL: the capture holds %zu TELEMETRY frames of the %zu the replay made (more than the tail of %zu)\n",
                n_fw, n_host, kTail);
    rc = 1;
  }
  std::printf(
      "firmware tick cost (last STATUS, %s): mean %u, max %u cycles of %u (%.1f %%); overruns %u; a CONFIG "
      "tick %u cycles; samples superseded %u\n",
      last.cycle_source == 2   ? "SysTick under QEMU -icount shift=0: instructions, no wait states"
      : last.cycle_source == 1 ? "DWT CYCCNT"
                               : "not measured",
      last.tick_cycles_mean, last.tick_cycles_max, kCyclesPerPeriod,
      100.0 * static_cast<double>(last.tick_cycles_max) / kCyclesPerPeriod, last.overruns, last.config_cycles_max,
      last.pil_superseded);
  std::printf("firmware tick parts (mean cycles): receive %u, estimator %u, control %u, frames %u, transmit %u\n",
              last.part_cycles_mean[lucid::link::kPartReceive], last.part_cycles_mean[lucid::link::kPartEstimator],
              last.part_cycles_mean[lucid::link::kPartControl], last.part_cycles_mean[lucid::link::kPartFrames],
              last.part_cycles_mean[lucid::link::kPartTransmit]);
  if (rc == 0) {
    std::printf("PIL == host float, bit for bit: %zu TELEMETRY frames (estimate, command, mode, flags) and %zu ACKs\n",
                common, common_acks);
  }
  return rc;
}
