// SPDX-License-Identifier: MIT
// `lucid plot KIND ...`: paper figures, drawn by lucid_analysis.plot (matplotlib) in the
// Python venv that scripts/setup creates; this command only finds the interpreter and the
// modules (tools/python, the generated types in the build tree) and runs it. Every argument
// after `plot` goes to the Python side (`lucid plot --help` lists the kinds).
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include "commands.hpp"
#include "lucid/config/config.hpp"

namespace lucid::tools {

Subcommand add_plot_command(CLI::App& parent) {
  auto* app = parent.add_subcommand("plot", "PNG figures: estimate, transparency, sensitivity, latency (matplotlib)");
  app->prefix_command();
  app->set_help_flag();  // --help goes to the Python side
  return {app, [app]() -> int {
            const char* env_python = std::getenv("LUCID_PYTHON");
            const std::string python =
                env_python != nullptr ? env_python : std::string(LUCID_SOURCE_DIR "/.venv/bin/python");
            if (!std::filesystem::exists(python)) {
              throw ConfigError("plot: no Python at '" + python + "': run scripts/setup (or set LUCID_PYTHON)");
            }
            std::string path = LUCID_SOURCE_DIR "/tools/python:" LUCID_BINARY_DIR "/python";
            if (const char* old = std::getenv("PYTHONPATH")) path += std::string(":") + old;
            setenv("PYTHONPATH", path.c_str(), 1);
            std::vector<std::string> args = {python, "-m", "lucid_analysis.plot"};
            for (const auto& a : app->remaining()) args.push_back(a);
            std::vector<char*> argv;
            argv.reserve(args.size() + 1);
            for (auto& a : args) argv.push_back(a.data());
            argv.push_back(nullptr);
            std::fflush(stdout);
            execv(python.c_str(), argv.data());
            throw ConfigError("plot: cannot run '" + python + "'");
          }};
}

}  // namespace lucid::tools
