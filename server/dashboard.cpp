// The dashboard: the built bundle in web/dist (index.html, assets/, top-level files such as
// favicon.ico) or, when it is absent, a small embedded page that lists the job kinds.
#include "server/app.h"
#include "server/handlers.h"
#include "server/problem.h"
#include "server/request_guard.h"

namespace reorient::api {
namespace {

namespace fs = std::filesystem;

const char* kEmbeddedPage = R"HTML(<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>reorient</title>
<style>body{font:15px system-ui,sans-serif;margin:2rem;max-width:60rem;color:#222}
code{background:#f3f3f3;padding:0 .3em}li{margin:.3em 0}</style></head>
<body><h1>reorient</h1>
<p>Experiment server for rotation-aware point-cloud embeddings and vision-based in-hand
reorientation. Server <span id="v">...</span>, status <span id="h">...</span>.
The full dashboard appears here once it is built (<code>web/dist</code>).</p>
<h2>Job kinds</h2><ul id="k"></ul>
<h2>Jobs</h2><ul id="j"></ul>
<script>
const el = (tag, text) => {
  const e = document.createElement(tag);
  e.textContent = text;
  return e;
};
const get = (path) => fetch(path).then((r) => r.json());
get('/api/version').then((v) => { document.getElementById('v').textContent = v.version; });
get('/api/health').then((h) => { document.getElementById('h').textContent = h.status; });
get('/api/kinds').then((kinds) => {
  const ul = document.getElementById('k');
  for (const k of kinds) {
    const li = el('li', ' ' + k.description);
    li.prepend(el('code', k.kind));
    ul.append(li);
  }
});
get('/api/jobs?limit=20').then((page) => {
  const ul = document.getElementById('j');
  for (const j of page.jobs) {
    const pct = Math.round(100 * j.progress.fraction);
    const li = el('li', ` ${j.kind} ${j.state} ${pct}% ${j.progress.message}`);
    li.prepend(el('code', '#' + j.id));
    ul.append(li);
  }
});
</script></body></html>
)HTML";

bool have_bundle(const App& app) {
  std::error_code ec;
  return !app.options.web_dir.empty() &&
         fs::is_regular_file(app.options.web_dir / "index.html", ec);
}

void serve_from(App& app, const fs::path& base, const std::string& rel, httplib::Response& res,
                bool immutable) {
  if (!have_bundle(app)) throw ApiError(404, "the dashboard bundle (web/dist) is not built");
  const auto path = resolve_inside(base, rel);
  std::error_code ec;
  if (!path || !fs::is_regular_file(*path, ec)) throw ApiError(404, "no such file");
  // Vite names assets by content hash: they never change under one name.
  res.set_header("Cache-Control", immutable ? "public, max-age=31536000, immutable" : "no-cache");
  send_file(res, path->string(), content_type_for(path->filename().string()));
}

}  // namespace

void get_dashboard(App& app, const httplib::Request& req, httplib::Response& res) {
  res.set_header("Cache-Control", "no-cache");
  if (have_bundle(app)) {
    send_file(res, (app.options.web_dir / "index.html").string(), "text/html; charset=utf-8");
  } else {
    res.set_content(kEmbeddedPage, "text/html; charset=utf-8");
  }
}

void get_dashboard_asset(App& app, const httplib::Request& req, httplib::Response& res) {
  serve_from(app, app.options.web_dir / "assets", req.matches[1], res, true);
}

void get_dashboard_file(App& app, const httplib::Request& req, httplib::Response& res) {
  serve_from(app, app.options.web_dir, req.matches[1], res, false);
}

}  // namespace reorient::api
