// Runs the haze binary under test (HAZE_BINARY) for end-to-end tests.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace haze::test {

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

/// Runs a shell command line; its stdout and stderr are captured together.
inline CommandResult RunCommand(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  CommandResult r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, pipe)) r.output.append(buf, n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// The haze binary under test; `env` is prepended to the command line (VAR=value ...).
inline CommandResult RunHaze(const std::string& args, const std::string& env = "") {
  return RunCommand(env + " " + std::string(HAZE_BINARY) + " " + args);
}

}  // namespace haze::test
