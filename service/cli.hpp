// Sub-commands of the `snowsph` command line. Each returns the process exit code: 0 success, 1 the run
// itself failed (unstable, cancelled), 2 bad input or usage.
#pragma once
#include <string>
#include <vector>

namespace snowsph::cli {

int cmd_run(const std::vector<std::string>& args);
int cmd_check(const std::vector<std::string>& args);
int cmd_params(const std::vector<std::string>& args);
int cmd_bench(const std::vector<std::string>& args);
int cmd_serve(const std::vector<std::string>& args);  // serve.cpp: the HTTP job service
int cmd_study(const std::vector<std::string>& args);  // cli_study.cpp: work-precision studies and sweeps

// Parses "--threads N" style options; throws UsageError on a bad value.
struct UsageError : std::runtime_error { using std::runtime_error::runtime_error; };
int int_option(const std::string& name, const std::string& value, int min, int max);

}  // namespace snowsph::cli
