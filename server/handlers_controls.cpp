// POST /api/jobs/{id}/controls: a command for a running job of a kind that takes them (an
// interactive session, engine/jobs/interactive_jobs.h). The server validates the body with the
// kind's parser and stores it; the job process reads it from the store at its next tick
// (RunContext::take_controls). Only the holder of the job's control token, handed out once in
// the submission's answer, may send controls; anyone who may read the job may watch it.
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <stdexcept>

#include "engine/jobs/registry.h"
#include "server/app.h"
#include "server/auth.h"
#include "server/handlers.h"
#include "server/problem.h"
#include "server/request_guard.h"

namespace reorient::api {
std::string new_control_token() {
  unsigned char bytes[16];
  const int fd = ::open("/dev/urandom", O_RDONLY | O_CLOEXEC);
  const bool ok = fd >= 0 && ::read(fd, bytes, sizeof bytes) == static_cast<ssize_t>(sizeof bytes);
  if (fd >= 0) ::close(fd);
  if (!ok) throw std::runtime_error("cannot read /dev/urandom for a control token");
  std::string out;
  char hex[3];
  for (unsigned char b : bytes) {
    std::snprintf(hex, sizeof hex, "%02x", b);
    out += hex;
  }
  return out;
}

void send_control(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  const auto id = existing_job_id(app, req);
  const auto job = app.store.job(id);
  if (!job) throw ApiError(404, "no job " + std::to_string(id));
  const JobKind* kind = builtin_registry().find(job->kind);
  if (!kind || !kind->control)
    throw ApiError(409, "job " + std::to_string(id) + " (" + job->kind +
                            ") takes no controls; only interactive sessions (sim.interactive) do");
  const auto token = app.store.control_token(id);
  const std::string presented = req.get_header_value("X-Control-Token");
  if (presented.empty())
    throw ApiError(401, "controls of job " + std::to_string(id) +
                            " need its control token (header X-Control-Token), which the "
                            "submission's answer carried",
                   "X-Control-Token");
  if (!token || !same_secret(presented, *token))
    throw ApiError(403, "only the holder of job " + std::to_string(id) +
                            "'s control token may send controls (X-Control-Token does not match)",
                   "X-Control-Token");
  if (store::is_terminal(job->state))
    throw ApiError(409, "job " + std::to_string(id) + " already ended (" +
                            enum_name(job->state) + "): it takes no more controls");
  const json body = parse_json_body(req.body);
  const json control = kind->control(body);  // ConfigError -> 422 naming the member
  const std::int64_t cid = app.store.add_control(id, control);
  send_json(res, {{"control_id", cid}, {"job_id", id}, {"control", control}}, 202);
}

}  // namespace reorient::api
