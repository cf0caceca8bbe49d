// What the handlers share: the options, the store, the scheduler, the security gate and the SSE
// hub, and the folders jobs may open. One App per server.
#pragma once

#include "server/auth.h"
#include "server/http_server.h"
#include "server/path_guard.h"
#include "server/scheduler.h"
#include "server/sse.h"
#include "server/store.h"

namespace reorient::api {

struct App {
  explicit App(const ServerOptions& o);

  ServerOptions options;
  store::Store store;
  StreamHub hub;
  Scheduler scheduler;
  Security security;
  PathGuard paths;  ///< what submitted jobs may open
};

}  // namespace reorient::api
