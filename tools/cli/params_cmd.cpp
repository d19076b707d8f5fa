// SPDX-License-Identifier: MIT
// `lucid params`: every configuration key from the packages' parameter tables.
//   lucid params              the reference (Markdown: docs/parameters.md is this output)
//   lucid params --toml       the defaults as a TOML file (a starting point for a new bench)
//   lucid params --resolved   the configuration after --config files and --section.key overrides
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "lucid/config/config.hpp"

namespace lucid::tools {

Subcommand add_params_command(CLI::App& parent) {
  auto* app = parent.add_subcommand("params", "every configuration key: default, allowed values, unit, help");
  struct Args {
    bool toml = false, resolved = false;
  };
  auto a = std::make_shared<Args>();
  auto config = std::make_shared<SystemConfig>();
  auto cli = std::make_shared<CliConfig>(*app, *config, all_sections());
  auto* toml = app->add_flag("--toml", a->toml, "print the compiled defaults as TOML");
  app->add_flag("--resolved", a->resolved, "print the configuration the files and overrides give, as TOML")
      ->excludes(toml);
  return {app, [a, config, cli] {
            if (a->resolved) {
              cli->resolve();
              std::printf("%s", cli->schema().to_toml().c_str());
            } else if (a->toml) {
              SystemConfig defaults;
              std::printf("%s", ConfigSchema(defaults).to_toml().c_str());
            } else {
              std::printf("%s", parameter_reference().c_str());
            }
            return 0;
          }};
}

}  // namespace lucid::tools
