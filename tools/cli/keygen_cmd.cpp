// SPDX-License-Identifier: MIT
// `lucid keygen -o FILE`: a new key for authenticated requests (docs/SAFETY.md, "Authenticated
// requests"), 32 random bytes as hex in a file of mode 0600. Copy it to every machine that runs
// lucid-controller, lucid-estimator, lucid-node, lucid-hw-bridge or `lucid request`, and point
// --key-file or $LUCID_KEY_FILE at it.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "lucid/common/request_auth.hpp"

namespace lucid::tools {

Subcommand add_keygen_command(CLI::App& parent) {
  auto* app = parent.add_subcommand(
      "keygen", "make a key for authenticated requests: a new file of mode 0600 (share it with the operators only)");
  struct Args {
    std::string path;
    bool force = false;
  };
  auto a = std::make_shared<Args>();
  app->add_option("-o,--output", a->path, "the key file to create")->required();
  app->add_flag("--force", a->force, "replace an existing file");
  return {app, [a] {
            write_key_file(a->path, generate_key(), a->force);  // ConfigError: exists, or cannot be written
            std::printf("wrote a new request key to %s (mode 0600); give it with --key-file or $%s\n", a->path.c_str(),
                        kKeyFileEnv);
            return 0;
          }};
}

}  // namespace lucid::tools
