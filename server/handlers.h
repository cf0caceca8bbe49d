// The API's handlers: thin functions from a request to a response. Validation errors are thrown
// (ApiError, ConfigError) and turned into problem responses by map_exception.
#pragma once

#include <httplib.h>

#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>

#include "engine/core/config.h"
#include "server/store.h"

namespace reorient::api {

struct App;

#define REORIENT_HANDLER(name) \
  void name(App& app, const httplib::Request& req, httplib::Response& res)

// handlers_jobs.cpp
REORIENT_HANDLER(get_health);
REORIENT_HANDLER(get_version);
REORIENT_HANDLER(get_kinds);
REORIENT_HANDLER(list_presets);
REORIENT_HANDLER(list_jobs);
REORIENT_HANDLER(submit_job);
REORIENT_HANDLER(get_job);
REORIENT_HANDLER(delete_job);
REORIENT_HANDLER(cancel_job);
REORIENT_HANDLER(resume_job);
// handlers_data.cpp
REORIENT_HANDLER(get_metrics);
REORIENT_HANDLER(get_log);
REORIENT_HANDLER(list_artifacts);
REORIENT_HANDLER(get_artifact);
REORIENT_HANDLER(list_snapshots);
REORIENT_HANDLER(get_cloud);
REORIENT_HANDLER(get_latest_frame);
// handlers_controls.cpp
REORIENT_HANDLER(send_control);
// sse.cpp
REORIENT_HANDLER(stream_events);
// dashboard.cpp
REORIENT_HANDLER(get_dashboard);
REORIENT_HANDLER(get_dashboard_asset);
REORIENT_HANDLER(get_dashboard_file);

#undef REORIENT_HANDLER

/// A fresh control token (32 hex digits from /dev/urandom; handlers_controls.cpp).
std::string new_control_token();

// Shared helpers (handlers_jobs.cpp).
/// Rejects query parameters the endpoint does not know (access_token is always allowed).
void only_params(const httplib::Request& req, std::initializer_list<const char*> known);
void send_json(httplib::Response& res, const json& body, int status = 200);
/// The {id} path parameter (matches[1]) of an existing job; throws 400 / 404.
std::int64_t existing_job_id(App& app, const httplib::Request& req);
/// Streams a file (Content-Length known, read in chunks); throws 404 when it cannot be opened.
void send_file(httplib::Response& res, const std::string& path, const std::string& content_type);
/// Content type for a file name by extension (application/octet-stream when unknown).
std::string content_type_for(const std::string& filename);

// The API's URLs, built here rather than in the store (which records what a job produced, not
// where the API serves it).
/// /api/jobs/{id} (handlers_jobs.cpp).
std::string job_url(std::int64_t id);
/// /api/jobs/{id}/artifacts/{path} (handlers_data.cpp, like the ones below).
std::string artifact_url(std::int64_t job_id, const std::string& path);
/// Where a snapshot's payload is served: a cloud by id, a frame as the latest of its name
/// (only that one is served); nothing for other kinds.
std::optional<std::string> snapshot_url(std::int64_t job_id, std::int64_t sid,
                                        const std::string& kind, const std::string& name);
/// The snapshot as the API shows it: SnapshotInfo::to_json() plus "url" where there is one.
json snapshot_json(const store::SnapshotInfo& s);
/// Adds "url" to a snapshot event's data (as stored: SnapshotInfo::to_json()).
void add_snapshot_url(std::int64_t job_id, json* data);

}  // namespace reorient::api
