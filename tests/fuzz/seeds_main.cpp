// SPDX-License-Identifier: MIT
// lucid-fuzz-seeds DIR: writes the binary seeds of the fuzz targets into DIR/<target>/ (the
// text seeds are files in tests/fuzz/corpus/, config/bench.toml and lcmtypes/*.lcm). Every seed
// is made by the code that makes real inputs: LogWriter and lcm-gen's encoders for the logs and
// messages, the link's encode_frame for the board frames. A second log is the first damaged.
#include <sys/stat.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <lucid/actuator_cmd_t.hpp>
#include <lucid/controller_request_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/run_info_t.hpp>
#include <lucid/sensor_sample_t.hpp>

#include "lucid/link/frames.hpp"
#include "lucid/tools/lcm_log.hpp"
#include "lucid/tools/lcm_schema.hpp"

namespace {

void make_dir(const std::string& path) {
  if (mkdir(path.c_str(), 0755) != 0 && errno != EEXIST) {
    std::fprintf(stderr, "lucid-fuzz-seeds: cannot create '%s': %s\n", path.c_str(), std::strerror(errno));
    std::exit(1);
  }
}

void write_file(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr || std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size() || std::fclose(f) != 0) {
    std::fprintf(stderr, "lucid-fuzz-seeds: cannot write '%s': %s\n", path.c_str(), std::strerror(errno));
    std::exit(1);
  }
}

std::vector<uint8_t> read_file(const std::string& path) {
  std::vector<uint8_t> bytes;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) std::exit(1);
  int c = 0;
  while ((c = std::fgetc(f)) != EOF) bytes.push_back(static_cast<uint8_t>(c));
  std::fclose(f);
  return bytes;
}

template <class Msg>
std::vector<uint8_t> encode(const Msg& m) {
  std::vector<uint8_t> out(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(out.data(), 0, static_cast<int>(out.size()));
  return out;
}

lucid::sensor_sample_t sample(int64_t seq) {
  lucid::sensor_sample_t s{};
  s.utime = 1'000'000 + seq * 200;
  s.seq = seq;
  s.x_r = 0.01 * static_cast<double>(seq);
  s.f_r = 1.5;
  return s;
}

lucid::run_info_t run_info() {
  lucid::run_info_t r{};
  r.tool = "lucid-fuzz-seeds";
  r.config_toml = "[robot]\nmass_kg = 2.0\n";
  for (const auto& t : lucid::tools::LcmTypeRegistry::embedded().types()) {
    r.type_names.push_back(t.full_name());
    r.type_fingerprints.push_back(t.fingerprint);
  }
  r.num_types = static_cast<int32_t>(r.type_names.size());
  return r;
}

void log_seeds(const std::string& dir) {
  const std::string intact = dir + "/intact.lcmlog";
  {
    lucid::tools::LogWriter w(intact);
    w.write_message(0, "RUN_INFO", run_info());
    for (int64_t seq = 1; seq <= 3; ++seq) {
      w.write_message(seq * 200, "SENSOR", sample(seq));
      lucid::estimate_t e{};
      e.seq = seq;
      e.f_i = 0.5;
      w.write_message(seq * 200 + 50, "ESTIMATE", e);
      lucid::actuator_cmd_t c{};
      c.seq = seq;
      w.write_message(seq * 200 + 100, "COMMAND", c);
    }
    w.write_message(800, "CONTROLLER_STATUS", lucid::controller_status_t{});
    const uint8_t garbage[] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
    w.write(900, "SOMETHING_ELSE", garbage, sizeof garbage);
    w.close();
  }
  // Damaged: a flipped byte in the second event's header, and cut inside the last event.
  std::vector<uint8_t> bytes = read_file(intact);
  bytes[bytes.size() / 3] ^= 0xFFU;
  bytes.resize(bytes.size() - 5);
  write_file(dir + "/damaged.lcmlog", bytes);
}

void schema_seed(const std::string& dir, const char* type, const std::vector<uint8_t>& message) {
  for (const auto& src : lucid::tools::embedded_lcm_sources()) {
    if (std::strstr(src.file, type) == nullptr) continue;
    std::vector<uint8_t> bytes(src.text, src.text + std::strlen(src.text));
    bytes.push_back(0);
    bytes.insert(bytes.end(), message.begin(), message.end());
    write_file(dir + "/" + type, bytes);
    return;
  }
  std::fprintf(stderr, "lucid-fuzz-seeds: no embedded %s.lcm\n", type);
  std::exit(1);
}

template <class P>
void frame_seed(const std::string& dir, const char* name) {
  uint8_t buf[lucid::link::kMaxWireSize];
  const std::size_t n = lucid::link::encode_frame(P{}, 1, buf, sizeof buf);
  write_file(dir + "/" + name, std::vector<uint8_t>(buf, buf + n));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: lucid-fuzz-seeds DIR\n");
    return 2;
  }
  const std::string root = argv[1];
  make_dir(root);
  for (const char* t : {"log_reader", "lcm_schema", "link_frame"}) make_dir(root + "/" + t);
  log_seeds(root + "/log_reader");
  const std::string schema = root + "/lcm_schema";
  schema_seed(schema, "sensor_sample_t", encode(sample(7)));
  schema_seed(schema, "run_info_t", encode(run_info()));
  lucid::controller_request_t request{};
  request.kind = lucid::controller_request_t::KIND_ARM;
  request.session_id = 42;
  schema_seed(schema, "controller_request_t", encode(request));
  schema_seed(schema, "controller_status_t", encode(lucid::controller_status_t{}));
  schema_seed(schema, "estimate_t", encode(lucid::estimate_t{}));
  using namespace lucid::link;
  const std::string link = root + "/link_frame";
  frame_seed<TelemetryPayload>(link, "telemetry");
  frame_seed<StatusPayload>(link, "status");
  frame_seed<AckPayload>(link, "ack");
  frame_seed<HeartbeatPayload>(link, "heartbeat");
  frame_seed<RequestPayload>(link, "request");
  frame_seed<ConfigPayload>(link, "config");
  frame_seed<HostCommandPayload>(link, "host_command");
  frame_seed<PilSensorPayload>(link, "pil_sensor");
  return 0;
}
