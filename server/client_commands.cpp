#include "server/client_commands.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "engine/core/fs.h"
#include "server/cli_args.h"
#include "server/client.h"

namespace reorient::cli {
namespace {

using client::ApiClient;
using client::Reply;

const char* kConnectionHelp = R"(
  --server   server URL (default $REORIENT_SERVER or http://127.0.0.1:8080)
  --token    Bearer token (default $REORIENT_TOKEN)
)";

const char* kSubmitHelp =
    R"(usage: reorient submit SPEC.json [--set config.path=value]... [--name NAME]
                      [--idempotency-key KEY] [--watch] [--server URL] [--token T]

Submits a job to a running server and prints {"id": ...}. The spec is checked by the server;
an invalid one is reported with its field path (exit status 2).
  --set              override one field (value parsed as JSON, else a string); repeatable
  --name             a label for the job
  --idempotency-key  retrying with the same key and spec returns the same job
  --watch            then follow the job like `reorient watch`)";

const char* kStatusHelp =
    R"(usage: reorient status [ID] [--state S] [--limit N] [--server URL] [--token T]

Without ID: a table of the newest jobs (optionally of one state). With ID: the job as JSON.)";

const char* kWatchHelp = R"(usage: reorient watch ID [--quiet] [--server URL] [--token T]

Follows the job's event stream (reconnecting without losing events) and prints progress, state
changes and log lines until the job ends.
  --quiet    print only state changes
exit status: 0 succeeded, 1 failed, 3 cancelled, 4 interrupted, 2 bad request / no such job.)";

const char* kCancelHelp = R"(usage: reorient cancel ID [--server URL] [--token T]

Asks the server to cancel the job (SIGTERM, then SIGKILL after the server's grace period).)";

const std::vector<std::string> kConnectionFlags = {"server", "token"};

std::vector<std::string> with_connection(std::vector<std::string> flags) {
  flags.insert(flags.end(), kConnectionFlags.begin(), kConnectionFlags.end());
  return flags;
}

ApiClient connect(const Args& args) {
  const char* env_server = std::getenv("REORIENT_SERVER");
  const char* env_token = std::getenv("REORIENT_TOKEN");
  try {
    return ApiClient(args.get("server", env_server ? env_server : "http://127.0.0.1:8080"),
                     args.get("token", env_token ? env_token : ""));
  } catch (const client::ClientError& e) {
    throw UsageError(e.what());
  }
}

std::string job_id_arg(const Args& args) {
  if (args.positionals().size() != 1) throw UsageError("expects one job ID");
  const std::string id = args.positionals()[0];
  if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
    throw UsageError("job ID must be a number, got \"" + id + "\"");
  return id;
}

int fail(const Reply& r) {
  std::fprintf(stderr, "reorient: %s\n", r.problem().c_str());
  const json j = r.json_body();
  if (j.is_object() && j.contains("field"))
    std::fprintf(stderr, "reorient: field: %s\n", j["field"].get<std::string>().c_str());
  return r.status == 401 || r.status == 403 ? 2 : (r.status >= 500 ? 1 : 2);
}

int exit_for_state(const std::string& state) {
  if (state == "succeeded") return 0;
  if (state == "cancelled") return 3;
  if (state == "interrupted") return 4;
  return 1;
}

std::string format_eta(const json& eta) {
  if (!eta.is_number()) return "--";
  const long s = std::lround(eta.get<double>());
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s / 60) % 60);
  else if (s >= 60)
    std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%lds", s);
  return buf;
}

int watch(ApiClient& api, const std::string& id, bool quiet) {
  Reply r = api.get("/api/jobs/" + id);
  if (r.status != 200) return fail(r);
  std::string state = r.json_body().value("state", "");
  const bool tty = ::isatty(STDOUT_FILENO);
  auto last_print = std::chrono::steady_clock::now() - std::chrono::hours(1);
  bool bar_drawn = false;
  auto end_bar = [&] {
    if (bar_drawn) std::fputc('\n', stdout);
    bar_drawn = false;
  };
  api.stream(
      "/api/jobs/" + id + "/events?types=state,progress,log", [&](const client::SseEvent& e) {
        const json d = json::parse(e.data, nullptr, false);
        if (!d.is_object()) return true;
        if (e.type == "state") {
          state = d.value("state", state);
          end_bar();
          std::printf("job %s %s%s%s\n", id.c_str(), state.c_str(), d.contains("error") ? ": " : "",
                      d.contains("error") ? d["error"].get<std::string>().c_str() : "");
        } else if (e.type == "progress" && !quiet) {
          const auto now = std::chrono::steady_clock::now();
          if (!tty && now - last_print < std::chrono::milliseconds(500)) return true;
          last_print = now;
          const double f = d.value("fraction", 0.0);
          const std::string msg = d.value("message", "");
          std::printf(tty ? "\r\033[2K[%5.1f%%] ETA %s  %s" : "[%5.1f%%] ETA %s  %s\n", 100.0 * f,
                      format_eta(d["eta_s"]).c_str(), msg.substr(0, 70).c_str());
          bar_drawn = tty;
        } else if (e.type == "log" && !quiet) {
          end_bar();
          std::printf("| %s\n", d.value("line", "").c_str());
        }
        std::fflush(stdout);
        return true;
      });
  end_bar();
  r = api.get("/api/jobs/" + id);
  if (r.status == 200) state = r.json_body().value("state", state);
  return exit_for_state(state);
}

}  // namespace

int cmd_submit(int argc, char** argv) {
  Args args(argc, argv, 2, with_connection({"set", "name", "idempotency-key"}), {"watch"});
  if (args.has("help")) return std::printf("%s%s", kSubmitHelp, kConnectionHelp), 0;
  if (args.positionals().size() != 1) throw UsageError("submit expects one SPEC.json file");
  json doc;
  try {
    doc = json::parse(read_file(args.positionals()[0]));
    for (const auto& s : args.all("set")) config::apply_override(&doc, s);
  } catch (const json::parse_error& e) {
    std::fprintf(stderr, "reorient: %s: invalid JSON: %s\n", args.positionals()[0].c_str(),
                 e.what());
    return 2;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "reorient: %s\n", e.what());
    return 2;
  }
  if (args.has("name") && doc.is_object()) doc["name"] = args.get("name");
  ApiClient api = connect(args);
  const Reply r = api.post("/api/jobs", doc.dump(), args.get("idempotency-key"));
  if (r.status != 201 && r.status != 200) return fail(r);
  const json j = r.json_body();
  std::cout << j.dump() << std::endl;
  if (!args.has("watch")) return 0;
  return watch(api, std::to_string(j["id"].get<std::int64_t>()), false);
}

int cmd_status(int argc, char** argv) {
  Args args(argc, argv, 2, with_connection({"state", "limit"}), {});
  if (args.has("help")) return std::printf("%s%s", kStatusHelp, kConnectionHelp), 0;
  ApiClient api = connect(args);
  if (!args.positionals().empty()) {
    const Reply r = api.get("/api/jobs/" + job_id_arg(args));
    if (r.status != 200) return fail(r);
    std::cout << r.json_body().dump(2) << std::endl;
    return 0;
  }
  std::string q = "/api/jobs?limit=" + std::to_string(args.get_int("limit", 20, 1, 1000));
  if (args.has("state")) q += "&state=" + args.get("state");
  const Reply r = api.get(q);
  if (r.status != 200) return fail(r);
  const json j = r.json_body();
  std::printf("%-6s %-20s %-12s %7s  %s\n", "ID", "KIND", "STATE", "PROGRESS", "MESSAGE");
  for (const auto& job : j["jobs"])
    std::printf("%-6lld %-20s %-12s %6.1f%%  %s\n",
                static_cast<long long>(job["id"].get<std::int64_t>()),
                job["kind"].get<std::string>().c_str(), job["state"].get<std::string>().c_str(),
                100.0 * job["progress"]["fraction"].get<double>(),
                job["progress"]["message"].get<std::string>().substr(0, 60).c_str());
  std::printf("(%lld jobs in total)\n", static_cast<long long>(j["total"].get<std::int64_t>()));
  return 0;
}

int cmd_watch(int argc, char** argv) {
  Args args(argc, argv, 2, with_connection({}), {"quiet"});
  if (args.has("help")) return std::printf("%s%s", kWatchHelp, kConnectionHelp), 0;
  ApiClient api = connect(args);
  try {
    return watch(api, job_id_arg(args), args.has("quiet"));
  } catch (const client::ClientError& e) {
    std::fprintf(stderr, "reorient: %s\n", e.what());
    return 2;
  }
}

int cmd_cancel(int argc, char** argv) {
  Args args(argc, argv, 2, with_connection({}), {});
  if (args.has("help")) return std::printf("%s%s", kCancelHelp, kConnectionHelp), 0;
  ApiClient api = connect(args);
  const Reply r = api.post("/api/jobs/" + job_id_arg(args) + "/cancel", "");
  if (r.status != 200 && r.status != 202) return fail(r);
  std::cout << r.json_body().dump() << std::endl;
  return 0;
}

}  // namespace reorient::cli
