// SPDX-License-Identifier: MIT
#pragma once
// The one parallel runner of lucid's studies (sweeps, the sensitivity and transparency
// studies): tasks 0..n-1 on a pool of `threads` threads, each task's exception kept as its
// error text, never propagated across threads. `stop()` (optional) ends the handing out of new
// tasks (a failed write: the tasks in flight still finish).

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <functional>
#include <string>
#include <thread>
#include <vector>

namespace lucid::tools {

/// The default pool size: one thread per core.
[[nodiscard]] inline unsigned default_threads() { return std::max(1U, std::thread::hardware_concurrency()); }

/// Runs task(i) for every i in [0, n) on min(threads, n) threads; returns one error text per
/// task ("" when it succeeded).
inline std::vector<std::string> run_parallel(std::size_t n, unsigned threads,
                                             const std::function<void(std::size_t)>& task,
                                             const std::function<bool()>& stop = {}) {
  std::vector<std::string> errors(n);
  std::atomic<std::size_t> next{0};
  const auto worker = [&] {
    for (std::size_t i = next++; i < n; i = next++) {
      if (stop && stop()) return;
      try {
        task(i);
      } catch (const std::exception& e) {
        errors[i] = e.what();
      } catch (...) {
        errors[i] = "unknown error";
      }
    }
  };
  const std::size_t count = std::min<std::size_t>(std::max(1U, threads), std::max<std::size_t>(n, 1));
  std::vector<std::thread> pool;
  pool.reserve(count);
  for (std::size_t t = 0; t < count; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  return errors;
}

}  // namespace lucid::tools
