#include "jobs/slurm_submit.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <set>
#include <stdexcept>

#include "engine/util/atomic_file.h"
#include "engine/util/json_params.h"
#include "jobs/manifest.h"
#include "jobs/shard_plan.h"

namespace haze {

namespace fs = std::filesystem;

namespace {

// Single-quoted for sh: safe for any path.
std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string SelfPath() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("haze") : p.string();
}

// Runs `command`, returns its stdout; throws with its output when it fails.
std::string Run(const std::string& command) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) throw std::runtime_error("cannot run: " + command);
  std::string out;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, pipe)) out.append(buf, n);
  const int status = pclose(pipe);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    throw std::runtime_error(
        command + " failed" +
        (code == 127 ? " (not found: is Slurm installed? --dry-run only writes the scripts)" : "") + ": " +
        out);
  }
  return out;
}

// `sbatch --parsable` prints "jobid" or "jobid;cluster".
std::string JobId(const std::string& out, const std::string& command) {
  std::smatch m;
  if (!std::regex_search(out, m, std::regex("^\\s*([0-9]+)")))
    throw std::runtime_error(command + ": no job id in \"" + out + "\"");
  return m[1];
}

// A Slurm job name from a manifest name (which may hold spaces or quotes):
// letters, digits, '_', '-' and '.', the rest as '_'.
std::string JobName(const std::string& name) {
  std::string out;
  for (char c : name)
    out += std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ? c : '_';
  return out;
}

std::string EnvExports() {
  std::string s;
  for (const char* name : {"HAZE_REFERENCE_DIR", "HAZE_CACHE_DIR", "XDG_CACHE_HOME"})
    if (const char* v = std::getenv(name)) s += "export " + std::string(name) + "=" + Quote(v) + "\n";
  return s;
}

}  // namespace

std::vector<int> ParseTaskList(const std::string& text, int shards) {
  std::set<int> out;
  const std::regex item("^([0-9]+)(-([0-9]+))?$");
  size_t at = 0;
  while (at <= text.size()) {
    const size_t comma = text.find(',', at);
    const std::string part = text.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    std::smatch m;
    if (!std::regex_match(part, m, item))
      throw std::invalid_argument("--tasks expects indices and ranges like 0,3,5-7, got \"" + text + "\"");
    const int lo = std::stoi(m[1]), hi = m[3].matched ? std::stoi(m[3]) : lo;
    if (lo > hi || hi >= shards)
      throw std::invalid_argument("--tasks: " + part + " is not within 0.." + std::to_string(shards - 1));
    for (int i = lo; i <= hi; ++i) out.insert(i);
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  return {out.begin(), out.end()};
}

SubmitResult SubmitSlurm(const SubmitOptions& o) {
  if (o.shards < 1) throw std::invalid_argument("--shards must be >= 1");
  ParseShardSplit(o.split);
  if (!o.time_limit.empty() &&
      !std::regex_match(o.time_limit, std::regex("^([0-9]+-)?[0-9]+(:[0-9]{2}){0,2}$")))
    throw std::invalid_argument("--time expects HH:MM:SS (or D-HH:MM:SS), got \"" + o.time_limit + "\"");
  const Manifest m = LoadManifest(o.manifest_path);
  if (ExpandManifest(m, o.only).empty())
    throw InputError(m.file, "", "no job matches --only \"" + o.only + "\"");
  const fs::path dir =
      fs::absolute(o.output_dir.empty() ? fs::path("results") / m.name : fs::path(o.output_dir));
  const fs::path slurm = dir / "slurm";
  const std::string haze = SelfPath(), manifest = fs::absolute(m.file).string();

  std::string head = "#!/bin/bash\n";
  auto directive = [&](const std::string& d) { head += "#SBATCH " + d + "\n"; };
  if (!o.partition.empty()) directive("--partition=" + o.partition);
  if (!o.time_limit.empty()) directive("--time=" + o.time_limit);
  if (o.cpus_per_task > 0) directive("--cpus-per-task=" + std::to_string(o.cpus_per_task));

  std::string array = head;
  array += "#SBATCH --job-name=haze-" + JobName(m.name) + "\n";
  array += "#SBATCH --array=0-" + std::to_string(o.shards - 1) +
           (o.array_limit > 0 ? "%" + std::to_string(o.array_limit) : "") + "\n";
  array += "#SBATCH --output=" + (slurm / "shard-%a.out").string() + "\n";
  array += "# Written by `haze submit`; one task per shard. A failed task can be run again alone:\n";
  array += "#   haze submit ... --tasks K   (or: sbatch --array=K this-file, then the merge job)\n";
  array += "set -euo pipefail\n" + EnvExports();
  array += "exec " + Quote(haze) + " run " + Quote(manifest) + " -q --resume -o " + Quote(dir.string()) +
           " --shard \"${SLURM_ARRAY_TASK_ID}/" + std::to_string(o.shards) + "\" --split " + o.split +
           (o.only.empty() ? "" : " --only " + Quote(o.only)) + " --threads \"${SLURM_CPUS_PER_TASK:-0}\"\n";

  std::string merge = "#!/bin/bash\n";
  if (!o.partition.empty()) merge += "#SBATCH --partition=" + o.partition + "\n";
  merge += "#SBATCH --job-name=haze-" + JobName(m.name) + "-merge\n";
  merge += "#SBATCH --output=" + (slurm / "merge.out").string() + "\n";
  merge += "# Written by `haze submit`; runs after every shard task succeeded (afterok).\n";
  merge += "set -euo pipefail\n" + EnvExports();
  merge += "exec " + Quote(haze) + " merge -q " + Quote(dir.string()) + "\n";

  SubmitResult r;
  r.array_script = (slurm / "shards.sbatch").string();
  r.merge_script = (slurm / "merge.sbatch").string();
  std::string tasks;
  for (int t : o.tasks) {
    if (!tasks.empty()) tasks += ',';
    tasks += std::to_string(t);
  }
  const std::string array_cmd = Quote(o.sbatch) + " --parsable" + (tasks.empty() ? "" : " --array=" + tasks) +
                                " " + Quote(r.array_script);
  if (o.dry_run) {
    std::printf(
        "# %s\n%s\n# %s\n%s\n# would run:\n%s\n%s --parsable --dependency=afterok:<array job id> %s\n",
        r.array_script.c_str(), array.c_str(), r.merge_script.c_str(), merge.c_str(), array_cmd.c_str(),
        Quote(o.sbatch).c_str(), Quote(r.merge_script).c_str());
    return r;
  }
  WriteTextAtomically(r.array_script, array);
  WriteTextAtomically(r.merge_script, merge);
  r.array_job_id = JobId(Run(array_cmd), array_cmd);
  const std::string merge_cmd =
      Quote(o.sbatch) + " --parsable --dependency=afterok:" + r.array_job_id + " " + Quote(r.merge_script);
  r.merge_job_id = JobId(Run(merge_cmd), merge_cmd);
  return r;
}

}  // namespace haze
