// The `reorient` command line: serve, run, kinds, bench, version.
#include "server/cli.h"

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <thread>

#include "bench/benchmarks.h"
#include "engine/core/fs.h"
#include "engine/jobs/registry.h"
#include "engine/jobs/run_dir.h"
#include "engine/learn/collective.h"
#include "server/cli_args.h"
#include "server/client_commands.h"
#include "server/http_server.h"
#include "server/job_runner.h"
#include "server/rank_launcher.h"
#include "server/version.h"

namespace reorient::cli {
namespace {

const char* kMainHelp = R"(reorient: experiment server for rotation-aware point-cloud embeddings

usage: reorient <command> [options]

commands:
  serve     run the HTTP/JSON server and the dashboard
  run       run one job in the foreground and write its run directory
  kinds     print every job kind with its config schema and defaults (JSON)
  bench     run a benchmark (one JSON object per measurement)
  version   print the version (JSON)
  submit    submit a job to a running server
  status    list a server's jobs, or show one
  watch     follow a job on a server until it ends
  cancel    cancel a job on a server

`reorient <command> --help` describes a command.
)";

const char* kServeHelp = R"(usage: reorient serve [--host 127.0.0.1] [--port 8080] [--data ./data]
                     [--max-jobs N] [--token T] [--public-read] [--web DIR] [--grace S]
                     [--max-streams N] [--allow-host NAME]... [--heartbeat S]
                     [--configs DIR] [--models DIR] [--allow-path DIR]...
                     [--job-wall S] [--job-memory MB] [--job-disk MB]

Serves the REST API under /api and the dashboard at /. Each job runs as its own process
(`reorient run --job ID`); jobs keep running when the server stops, and a restarted server
re-attaches to them (or marks them interrupted, resumable with POST /api/jobs/ID/resume).
  --host         address to bind (default 127.0.0.1; a non-loopback address requires --token)
  --port         TCP port (default 8080; 0 picks a free one)
  --data         data directory: job store (reorient.db) and runs/<id>/ (default ./data)
  --max-jobs     jobs running at once, FIFO queue beyond (default: cores / 2, at least 1)
  --token        Bearer token required for every request except /api/health and the page
  --public-read  with --token: allow read-only requests without the token
  --web          directory of the built dashboard (default: the source tree's web/dist)
  --grace        seconds between SIGTERM and SIGKILL when a job is cancelled (default 10)
  --max-streams  concurrent event streams (default 32; 503 beyond)
  --allow-host   another name clients use for this server (Host / Origin check); repeatable
  --heartbeat    seconds between keep-alive comments on idle event streams (default 15)
  --configs      directory of preset specs listed by GET /api/presets (default: configs/)
  --models       directory of shipped models (default: models/)
  --allow-path   another folder whose files submitted jobs may name; repeatable. A job's
                 path fields (meshes, checkpoints, datasets) must lie in the data directory,
                 --configs, --models or one of these, else the submission is refused (403)
  --job-wall     seconds a job may run; then it is stopped like a cancel and ends failed
                 naming the limit (default 0: no limit)
  --job-memory   MiB of address space per job process; an allocation beyond fails the job
                 with a message naming the limit (default 0: no limit)
  --job-disk     MiB a job's run directory may hold (and any one file it writes); past it the
                 job is killed and ends failed naming the limit (default 0: no limit)
                 These three are maxima: a spec's "limits": {"wall_s", "memory_mb", "disk_mb"}
                 may lower them for its job; a value above them is refused (422)
)";

const char* kRunHelp =
    R"(usage: reorient run SPEC.json [--set config.path=value]... [--out DIR] [--resume CKPT]
                    [--nproc N]
       reorient run --job ID --data DIR

Validates the spec ({"kind": ..., "config": {...}}), applies the overrides, runs the job in the
foreground and writes the run directory:
  DIR/spec.json     the resolved spec (defaults filled in)
  DIR/metrics.csv   step,name,value,wall_time
  DIR/summary.json  the job's final figures
  DIR/artifacts/    checkpoints, PLY, PNG, JSON
  --set      override one field, e.g. --set config.num_points=2048 (value parsed as JSON,
             else taken as a string); repeatable
  --out      run directory (default runs/<kind>-<YYYYmmdd-HHMMSS>)
  --resume   continue from a checkpoint written by an earlier run of the same job
  --nproc    data-parallel policy.train over N local ranks (c10d Gloo); rank k > 0 writes
             DIR/rank<k>/. Under torchrun's variables (RANK, WORLD_SIZE, MASTER_ADDR,
             MASTER_PORT) or srun's (SLURM_PROCID, SLURM_NTASKS) the process joins as one rank
  --job, --data  run job ID of the server's store in DIR (what the server starts for each job;
                 the run directory is DIR/runs/ID)
exit status: 0 success, 2 invalid spec (the message names the field path), 1 failed run.
)";

const char* kKindsHelp = R"(usage: reorient kinds [NAME]

Prints every job kind (or one) with its description, JSON schema and defaults, as JSON.
)";

const char* kVersionHelp = R"(usage: reorient version

Prints name, version, libtorch version and build type as JSON.
)";

void on_signal(int) { RunDirContext::request_stop(); }

std::string default_out(const std::string& kind) {
  char buf[32];
  std::time_t t = std::time(nullptr);
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", std::localtime(&t));
  return "runs/" + kind + "-" + buf;
}

int cmd_run(int argc, char** argv) {
  Args args(argc, argv, 2, {"set", "out", "resume", "job", "data", "nproc"}, {});
  if (args.has("help")) return std::fputs(kRunHelp, stdout), 0;
  if (args.has("job") || args.has("data")) {
    if (!args.has("job") || !args.has("data") || !args.positionals().empty() || args.has("set") ||
        args.has("out") || args.has("resume") || args.has("nproc"))
      throw UsageError("--job ID --data DIR go together and take no spec or other options");
    const std::string id = args.get("job");
    if (id.empty() || id.size() > 15 || id.find_first_not_of("0123456789") != std::string::npos)
      throw UsageError("--job expects a job id, got \"" + id + "\"");
    return run_job_process(std::stoll(id), args.get("data"));
  }
  if (args.positionals().size() != 1) throw UsageError("run expects one SPEC.json file");
  const std::string spec_path = args.positionals()[0];

  json doc;
  try {
    doc = json::parse(read_file(spec_path));
  } catch (const json::parse_error& e) {
    std::fprintf(stderr, "reorient: %s: invalid JSON: %s\n", spec_path.c_str(), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reorient: %s\n", e.what());
    return 2;
  }
  JobSpec spec;
  try {
    for (const auto& s : args.all("set")) config::apply_override(&doc, s);
    spec = builtin_registry().validate(doc);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "reorient: invalid spec %s: %s\n", spec_path.c_str(), e.what());
    return 2;
  }
  const JobKind* kind = builtin_registry().find(spec.kind);
  if (spec.limits.any())
    std::fprintf(stderr, "reorient: the spec's \"limits\" apply to server jobs; `reorient run` "
                         "does not enforce them\n");

  // Data parallel: as the launcher of N ranks, or as one rank of a launched run.
  const learn::RankInfo rank_info = learn::RankInfo::from_environment();
  const int nproc = args.get_int("nproc", 1, 1, 256);
  if ((nproc > 1 || rank_info.distributed()) && spec.kind != "policy.train")
    throw UsageError("--nproc / a distributed launch: " + spec.kind +
                     " does not train data-parallel (policy.train does)");
  if (nproc > 1 && rank_info.distributed())
    throw UsageError("--nproc inside a launched rank (RANK/WORLD_SIZE are set): launch once");
  if (nproc > 1) {
    const std::string out = args.get("out", default_out(spec.kind));
    std::vector<std::string> child{"run", spec_path};
    for (const auto& s : args.all("set")) child.insert(child.end(), {"--set", s});
    if (args.has("resume")) child.insert(child.end(), {"--resume", args.get("resume")});
    child.insert(child.end(), {"--out", out});
    return launch_ranks(nproc, child, out);
  }

  RunDirContext::Options opts;
  opts.progress_bar = ::isatty(STDERR_FILENO) && rank_info.rank == 0;
  if (args.has("resume")) {
    opts.resume_from = args.get("resume");
    if (!std::filesystem::exists(*opts.resume_from)) {
      std::fprintf(stderr, "reorient: --resume: no such checkpoint %s\n",
                   opts.resume_from->c_str());
      return 2;
    }
  }
  const std::string out = rank_out(args.get("out", default_out(spec.kind)), rank_info.rank);
  if (rank_info.distributed()) {
    std::fprintf(stderr, "reorient: %s joining\n", rank_info.describe().c_str());
    learn::set_process_collective(learn::Collective::connect(rank_info));
  }
  RunDirContext ctx(out, spec, opts);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::fprintf(stderr, "reorient: running %s -> %s\n", spec.kind.c_str(), out.c_str());
  try {
    kind->run(spec.config, ctx);
  } catch (const std::exception& e) {
    ctx.finish("failed", e.what());
    std::fprintf(stderr, "reorient: job failed: %s\n", e.what());
    return 1;
  }
  const bool stopped = ctx.should_stop();
  ctx.finish(stopped ? "cancelled" : "succeeded");
  std::fprintf(stderr, "reorient: %s: %s/summary.json\n", stopped ? "cancelled" : "done",
               out.c_str());
  return stopped ? 1 : 0;
}

int cmd_kinds(int argc, char** argv) {
  Args args(argc, argv, 2, {}, {});
  if (args.has("help")) return std::fputs(kKindsHelp, stdout), 0;
  json all = builtin_registry().describe();
  if (args.positionals().empty()) {
    std::cout << all.dump(2) << "\n";
    return 0;
  }
  for (const auto& k : all)
    if (k["kind"] == args.positionals()[0]) return std::cout << k.dump(2) << "\n", 0;
  throw UsageError("unknown kind \"" + args.positionals()[0] + "\"");
}

int cmd_version(int argc, char** argv) {
  Args args(argc, argv, 2, {}, {});
  if (args.has("help")) return std::fputs(kVersionHelp, stdout), 0;
  std::cout << version_info().dump(2) << "\n";
  return 0;
}

/// A number of seconds in [min, max] from --flag, or `fallback`.
double seconds_flag(const Args& args, const char* flag, double fallback, double min, double max) {
  if (!args.has(flag)) return fallback;
  const std::string v = args.get(flag);
  try {
    std::size_t used = 0;
    const double s = std::stod(v, &used);
    if (used == v.size() && s >= min && s <= max) return s;
  } catch (const std::exception&) {
  }
  throw UsageError("--" + std::string(flag) + " expects seconds in [" + std::to_string(min) + ", " +
                   std::to_string(max) + "], got \"" + v + "\"");
}

HttpServer* g_server = nullptr;
pid_t g_server_pid = 0;
void on_serve_signal(int) {
  // Only in the server itself: a forked job process that has not yet reset its handlers must
  // not shut down the listening socket it shares with the server (server/process.cpp also
  // blocks signals across fork; this is the second guard).
  if (g_server && ::getpid() == g_server_pid) g_server->stop();
}

int cmd_serve(int argc, char** argv) {
  Args args(argc, argv, 2,
            {"host", "port", "data", "max-jobs", "token", "web", "grace", "max-streams",
             "allow-host", "heartbeat", "configs", "models", "allow-path", "job-wall",
             "job-memory", "job-disk"},
            {"public-read"});
  if (args.has("help")) return std::fputs(kServeHelp, stdout), 0;
  ServerOptions o;
  o.host = args.get("host", o.host);
  o.port = args.get_int("port", 8080, 0, 65535);
  o.data_dir = args.get("data", "data");
  const int cores = static_cast<int>(std::thread::hardware_concurrency());
  o.max_jobs = args.get_int("max-jobs", std::max(1, cores / 2), 1, 1024);
  o.token = args.get("token");
  o.public_read = args.has("public-read");
  o.web_dir = args.get("web", std::string(REORIENT_WEB_DIR) + "/dist");
  o.configs_dir = args.get(
      "configs", (std::filesystem::path(REORIENT_WEB_DIR).parent_path() / "configs").string());
  o.models_dir = args.get(
      "models", (std::filesystem::path(REORIENT_WEB_DIR).parent_path() / "models").string());
  for (const auto& p : args.all("allow-path")) o.allow_paths.emplace_back(p);
  o.max_streams = args.get_int("max-streams", o.max_streams, 1, 4096);
  o.allow_hosts = args.all("allow-host");
  o.grace_s = seconds_flag(args, "grace", o.grace_s, 0, 86400);
  o.heartbeat_s = seconds_flag(args, "heartbeat", o.heartbeat_s, 0.05, 3600);
  o.job_limits.wall_s = seconds_flag(args, "job-wall", 0, 0, 365.0 * 86400);
  o.job_limits.memory_mb = args.get_int("job-memory", 0, 0, 1 << 24);
  o.job_limits.disk_mb = args.get_int("job-disk", 0, 0, 1 << 30);
  try {
    check_server_options(o);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  std::filesystem::create_directories(o.data_dir);
  HttpServer server(o);
  const int port = server.bind();
  g_server = &server;
  g_server_pid = ::getpid();
  std::signal(SIGINT, on_serve_signal);
  std::signal(SIGTERM, on_serve_signal);
  std::printf("reorient %s serving on http://%s:%d/  (dashboard: http://%s:%d/)\n",
              REORIENT_VERSION, o.host.c_str(), port, o.host.c_str(), port);
  std::fflush(stdout);
  server.serve();
  g_server = nullptr;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fputs(kMainHelp, stderr);
    return 2;
  }
  const std::string cmd = argv[1];
  try {
    if (cmd == "-h" || cmd == "--help" || cmd == "help") return std::fputs(kMainHelp, stdout), 0;
    if (cmd == "run") return cmd_run(argc, argv);
    if (cmd == "serve") return cmd_serve(argc, argv);
    if (cmd == "kinds") return cmd_kinds(argc, argv);
    if (cmd == "version" || cmd == "--version") return cmd_version(argc, argv);
    if (cmd == "bench") return bench::main(argc, argv);
    if (cmd == "submit") return cmd_submit(argc, argv);
    if (cmd == "status") return cmd_status(argc, argv);
    if (cmd == "watch") return cmd_watch(argc, argv);
    if (cmd == "cancel") return cmd_cancel(argc, argv);
    throw UsageError("unknown command \"" + cmd +
                     "\" (serve, run, kinds, bench, version, submit, status, watch, cancel)");
  } catch (const UsageError& e) {
    std::fprintf(stderr, "reorient %s: %s\n(see reorient %s --help)\n", cmd.c_str(), e.what(),
                 cmd.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reorient %s: %s\n", cmd.c_str(), e.what());
    return 1;
  }
}

}  // namespace reorient::cli
