// The demcal program: one subcommand per job, each in its own cmd_*.cpp
// (runs/cli/command_line.h runs them).
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "runs/cli/command_line.h"
#include "runs/executor/rank_dispatch.h"

int main(int argc, char** argv) {
  try {
    return demcal::RunCommandLine(std::vector<std::string>(argv, argv + argc), std::cout,
                                  std::cerr);
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "demcal: error: %s\n", ex.what());
    // Under mpirun the other ranks may be waiting for this one.
    demcal::AbortRanks(2);
    return 2;
  }
}
