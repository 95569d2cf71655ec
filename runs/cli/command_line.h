// The demcal program's command line, for the program and for a host that
// runs its commands in process (the Python module): the same options, the
// same checks and messages, the same output files.
#pragma once
#include <CLI/CLI.hpp>
#include <ostream>
#include <string>
#include <vector>

namespace demcal {

// Every subcommand registered on `app`, in the order `demcal --help` lists
// them; the returned commands run the one that was parsed.
struct Subcommand;
std::vector<Subcommand> AddAllCommands(CLI::App& app);

// Parses `args` (args[0] the program's name) and runs the subcommand it
// names. A parse error or --help writes CLI11's text to `out` / `err` and
// returns its exit code; an error of the command itself propagates as its
// exception (the program prints it, the Python module raises it).
int RunCommandLine(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

// The options of `command` (a subcommand's name) for a host that builds
// its arguments: long name without dashes (or the positional argument's
// name), whether it is a flag, whether it takes several values, its help.
struct CommandOption {
  std::string name, help;
  bool flag = false, repeatable = false, positional = false;
};
std::vector<CommandOption> CommandOptions(const std::string& command);

}  // namespace demcal
