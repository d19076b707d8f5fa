// SPDX-License-Identifier: MIT
#include "lucid/tools/decoded_log.hpp"

#include <cmath>
#include <cstdio>

namespace lucid::tools {

namespace {
constexpr int kProblemsPerChannel = 10;

std::string hex(int64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string where(const LogEvent& e) {
  return "event " + std::to_string(e.number) + " (byte " + std::to_string(e.offset) + ") on '" + e.channel + "'";
}
}  // namespace

DecodedLogReader::DecodedLogReader(const std::string& path, std::string prefix, const LcmTypeRegistry& registry)
    : reader_(path), path_(path), prefix_(std::move(prefix)), registry_(registry) {}

void DecodedLogReader::note(const std::string& channel, const std::string& what) {
  const int n = ++noted_[channel];
  if (n <= kProblemsPerChannel) problems_.push_back(what);
  if (n == kProblemsPerChannel + 1) {
    problems_.push_back("'" + channel + "': more problems of this channel are not listed (see the counts)");
  }
}

bool DecodedLogReader::next(DecodedEvent& out) {
  while (reader_.next(out.event)) {
    const LogEvent& ev = out.event;
    ChannelSummary& ch = channels_[ev.channel];
    ++ch.events;
    const bool prefixed = ev.channel.compare(0, prefix_.size(), prefix_) == 0;
    out.base_channel = prefixed ? ev.channel.substr(prefix_.size()) : std::string();
    const int64_t fp = message_fingerprint(ev.data.data(), ev.data.size());
    const auto known = lucid_channel_types().find(out.base_channel);
    const LcmStruct* type = nullptr;
    if (prefixed && known != lucid_channel_types().end()) {
      type = registry_.by_name(known->second);
      if (type != nullptr && fp != type->fingerprint) {
        const LcmStruct* other = registry_.by_fingerprint(fp);
        note(
            ev.channel,
            where(ev) + ": fingerprint " + hex(fp) + " is not " + type->full_name() + "'s " + hex(type->fingerprint) +
                (other != nullptr ? " (it is " + other->full_name() + "'s)" : " (recorded with other message types?)") +
                ": skipped");
        ++ch.skipped;
        ch.type = type->full_name();
        continue;
      }
    } else {
      type = registry_.by_fingerprint(fp);
      if (type == nullptr) {
        ++ch.skipped;
        if (ev.channel == "LCM_SELF_TEST") continue;  // LCM's own start-up message, not data
        if (unknown_.count(ev.channel) == 0) {
          unknown_[ev.channel] = where(ev) + ": unknown channel; its fingerprint " + hex(fp) + " matches no lucid type";
        }
        continue;
      }
    }
    if (type == nullptr) {  // a registry without the lucid types
      ++ch.skipped;
      continue;
    }
    ch.type = type->full_name();
    std::string error;
    if (!decode(*type, ev.data.data(), ev.data.size(), out.message, error)) {
      if (type->full_name() == "lucid.run_info_t") {
        note(ev.channel, "RUN_INFO at event " + std::to_string(ev.number) + " (byte " + std::to_string(ev.offset) +
                             ") is damaged: " + error + ": the run record is not used");
      } else {
        note(ev.channel, where(ev) + ": does not decode as " + type->full_name() + ": " + error + ": skipped");
      }
      ++ch.skipped;
      continue;
    }
    out.type = type;
    ++ch.decoded;
    if (type->full_name() == "lucid.run_info_t" && !has_run_info_) check_run_info(*type, out.message);
    return true;
  }
  return false;
}

void DecodedLogReader::check_run_info(const LcmStruct& type, const LcmMessage& m) {
  run_info_ = m;
  has_run_info_ = true;
  const auto& names = m[static_cast<std::size_t>(type.field_index("type_names"))].text;
  const auto& fps = m[static_cast<std::size_t>(type.field_index("type_fingerprints"))].integer;
  const auto& rev = m[static_cast<std::size_t>(type.field_index("git_revision"))].text;
  for (std::size_t i = 0; i < names.size() && i < fps.size(); ++i) {
    const LcmStruct* ours = registry_.by_name(names[i]);
    if (ours == nullptr) {
      problems_.push_back("RUN_INFO: the log's type " + names[i] + " is unknown to this build");
    } else if (ours->fingerprint != fps[i]) {
      problems_.push_back("RUN_INFO: the log was recorded with another " + names[i] + " (fingerprint " + hex(fps[i]) +
                          ", this build " + hex(ours->fingerprint) + ", recorded by revision " +
                          (rev.empty() ? std::string("?") : rev[0]) + "): its events cannot be decoded here");
    }
  }
}

std::vector<std::string> DecodedLogReader::problems() const {
  std::vector<std::string> all;
  for (const auto& p : reader_.problems()) all.push_back(path_ + ": " + p);
  for (const auto& p : problems_) all.push_back(path_ + ": " + p);
  for (const auto& [channel, first] : unknown_) {
    all.push_back(path_ + ": " + first + "; " + std::to_string(channels_.at(channel).skipped) +
                  " events of it skipped");
  }
  return all;
}

double field_value(const DecodedEvent& e, const std::string& field, std::size_t element) {
  if (e.type == nullptr) return std::nan("");
  const int i = e.type->field_index(field);
  if (i < 0) return std::nan("");
  const LcmFieldValue& v = e.message[static_cast<std::size_t>(i)];
  if (element >= v.real.size() && element >= v.integer.size()) return std::nan("");
  return v.as_double(element);
}

}  // namespace lucid::tools
