// How every wla3 server and tool parses its command line (CLI11): --help prints the
// options and their examples and exits 0; a usage error (an unknown flag, a missing or
// malformed value) prints what was wrong and how to get help, and exits kExitUsage.
//
//   CLI::App app{"wla3-worker: runs stage attempts"};
//   app.footer(Examples({"wla3-worker --name w1", "wla3-worker --name w2 --domain 42"}));
//   ... add options ...
//   if (auto rc = ParseCommandLine(app, argc, argv)) return *rc;
//
// Header-only: CLI11 is header-only and every binary already includes it.
#pragma once

#include <CLI/CLI.hpp>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

namespace wla3 {

// The exit code of a command line that cannot be used (as Python's argparse and most
// Unix tools). The `wla3` CLI is the exception: its 2 means "job cancelled", and a bad
// command line is refused with 4 (docs/cli.md).
inline constexpr int kExitUsage = 2;

// Parses; nullopt when the program should go on, else the code to exit with.
inline std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string name = argc > 0 ? argv[0] : "wla3";
    name = name.substr(name.rfind('/') + 1);
    std::cerr << name << ": " << e.what() << "\n"
              << "run '" << name << " --help' for the options and examples\n";
    return kExitUsage;
  }
  return std::nullopt;
}

// A --help footer: "examples:" then one indented command line each.
inline std::string Examples(const std::vector<std::string>& lines) {
  std::string out = "examples:";
  for (const std::string& l : lines) out += "\n  " + l;
  return out;
}

}  // namespace wla3
