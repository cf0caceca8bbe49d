// The store, the job writer, request checks and the SSE parser, without a server.
#include "server/store.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "engine/core/fs.h"
#include "engine/jobs/registry.h"
#include "server/client.h"
#include "server/handlers.h"
#include "server/job_writer.h"
#include "server/problem.h"
#include "server/request_guard.h"

namespace reorient {
namespace {

namespace fs = std::filesystem;
using store::State;

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("reorient_store_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

JobSpec sample_spec(int points) {
  return builtin_registry().validate(
      {{"kind", "assets.sample"}, {"config", {{"num_points", points}}}});
}

TEST(Store, JobStateMachineAndIdempotency) {
  const fs::path d = fresh_dir("states");
  store::Store s(d);
  const auto a = s.create_job(sample_spec(10), std::string("key"), "h1");
  EXPECT_TRUE(a.created);
  EXPECT_EQ(s.create_job(sample_spec(10), std::string("key"), "h1").id, a.id);
  EXPECT_FALSE(s.create_job(sample_spec(10), std::string("key"), "h1").created);
  EXPECT_THROW(s.create_job(sample_spec(11), std::string("key"), "h2"), store::IdempotencyConflict);
  const auto b = s.create_job(sample_spec(12), std::nullopt, "");
  EXPECT_EQ(s.queued_jobs(10), (std::vector<std::int64_t>{a.id, b.id}));

  State st;
  EXPECT_EQ(s.request_cancel(b.id, &st), store::CancelOutcome::kCancelledQueued);
  EXPECT_EQ(s.job(b.id)->state, State::kCancelled);
  EXPECT_FALSE(s.mark_running(b.id));
  EXPECT_TRUE(s.mark_running(a.id));
  EXPECT_EQ(s.request_cancel(a.id, &st), store::CancelOutcome::kRequested);
  EXPECT_EQ(s.request_cancel(a.id, &st), store::CancelOutcome::kAlreadyRequested);
  EXPECT_EQ(s.delete_job(a.id, &st), store::DeleteOutcome::kNotTerminal);
  EXPECT_EQ(s.resume(a.id, &st), store::ResumeOutcome::kNotResumable);
  store::Finish f;
  f.state = State::kInterrupted;
  f.error = "gone";
  EXPECT_TRUE(s.finish(a.id, {State::kRunning}, f));
  EXPECT_FALSE(s.finish(a.id, {State::kRunning}, f)) << "a finished job does not finish twice";
  EXPECT_EQ(s.resume(a.id, &st), store::ResumeOutcome::kQueued);
  const auto job = s.job(a.id);
  EXPECT_EQ(job->state, State::kQueued);
  EXPECT_EQ(job->attempt, 1);
  EXPECT_FALSE(job->error);
  EXPECT_EQ(s.request_cancel(a.id, &st), store::CancelOutcome::kCancelledQueued);
  EXPECT_EQ(s.delete_job(a.id, &st), store::DeleteOutcome::kDeleted);
  EXPECT_FALSE(s.job(a.id));
  EXPECT_EQ(s.delete_job(a.id, &st), store::DeleteOutcome::kNotFound);

  // Every transition left a state event, in order.
  std::vector<std::string> states;
  for (const auto& e : s.events_after(b.id, 0, 100)) states.push_back(e.data["state"]);
  EXPECT_EQ(states, (std::vector<std::string>{"queued", "cancelled"}));
  fs::remove_all(d);
}

TEST(Store, StateNamesRoundTrip) {
  const std::vector<std::pair<State, std::string>> expected = {
      {State::kQueued, "queued"},       {State::kRunning, "running"},
      {State::kSucceeded, "succeeded"}, {State::kFailed, "failed"},
      {State::kCancelled, "cancelled"}, {State::kInterrupted, "interrupted"}};
  ASSERT_EQ(enum_names(State{}).size(), expected.size());
  for (const auto& [state, name] : expected) {
    EXPECT_EQ(enum_name(state), name);
    EXPECT_EQ(find_enum<State>(name), state) << name;
    EXPECT_EQ(store::is_terminal(state), state != State::kQueued && state != State::kRunning);
  }
  EXPECT_FALSE(find_enum<State>("Queued"));
  EXPECT_FALSE(find_enum<State>(""));
  // What GET /api/jobs?state=bogus lists.
  EXPECT_EQ(enum_name_join<State>(), "queued, running, succeeded, failed, cancelled, interrupted");
}

// The documented outcome of every (action, state) pair: cancel ends a queued job and asks a
// running one to stop; resume requeues interrupted, failed or cancelled jobs; delete removes
// finished ones. Everything else is a conflict with the message the API has always sent.
TEST(Store, TransitionTableGivesEveryActionAndStateItsOutcome) {
  using store::Action;
  using store::Effect;
  struct Row {
    Action action;
    State from;
    Effect effect;
    State to;
  };
  const std::vector<Row> rows = {
      {Action::kCancel, State::kQueued, Effect::kFinish, State::kCancelled},
      {Action::kCancel, State::kRunning, Effect::kRequestCancel, State::kRunning},
      {Action::kCancel, State::kSucceeded, Effect::kRefuse, State::kSucceeded},
      {Action::kCancel, State::kFailed, Effect::kRefuse, State::kFailed},
      {Action::kCancel, State::kCancelled, Effect::kRefuse, State::kCancelled},
      {Action::kCancel, State::kInterrupted, Effect::kRefuse, State::kInterrupted},
      {Action::kResume, State::kQueued, Effect::kRefuse, State::kQueued},
      {Action::kResume, State::kRunning, Effect::kRefuse, State::kRunning},
      {Action::kResume, State::kSucceeded, Effect::kRefuse, State::kSucceeded},
      {Action::kResume, State::kFailed, Effect::kRequeue, State::kQueued},
      {Action::kResume, State::kCancelled, Effect::kRequeue, State::kQueued},
      {Action::kResume, State::kInterrupted, Effect::kRequeue, State::kQueued},
      {Action::kDelete, State::kQueued, Effect::kRefuse, State::kQueued},
      {Action::kDelete, State::kRunning, Effect::kRefuse, State::kRunning},
      {Action::kDelete, State::kSucceeded, Effect::kRemove, State::kSucceeded},
      {Action::kDelete, State::kFailed, Effect::kRemove, State::kFailed},
      {Action::kDelete, State::kCancelled, Effect::kRemove, State::kCancelled},
      {Action::kDelete, State::kInterrupted, Effect::kRemove, State::kInterrupted},
  };
  ASSERT_EQ(rows.size(), enum_names(Action{}).size() * enum_names(State{}).size());
  for (const auto& r : rows) {
    const auto t = store::transition(r.action, r.from);
    const std::string what = std::string(enum_name(r.action)) + " from " + enum_name(r.from);
    EXPECT_EQ(t.effect, r.effect) << what;
    EXPECT_EQ(t.to, r.to) << what;
  }
  EXPECT_EQ(store::refusal_message(Action::kCancel, 7, State::kSucceeded),
            "job 7 already ended (succeeded)");
  EXPECT_EQ(store::refusal_message(Action::kResume, 12, State::kRunning),
            "job 12 is running; only interrupted, failed or cancelled jobs can be resumed");
  EXPECT_EQ(store::refusal_message(Action::kDelete, 3, State::kQueued),
            "job 3 is queued; only finished jobs can be deleted (cancel it first)");
}

// The store's cancel / resume / delete do what the table says, for a job in every state.
TEST(Store, ActionsFollowTheTransitionTable) {
  using store::Action;
  using store::Effect;
  const fs::path d = fresh_dir("actions");
  store::Store s(d);
  auto job_in = [&](State st) {
    const auto id = s.create_job(sample_spec(10), std::nullopt, "").id;
    if (st == State::kQueued) return id;
    EXPECT_TRUE(s.mark_running(id));
    if (st == State::kRunning) return id;
    store::Finish f;
    f.state = st;
    EXPECT_TRUE(s.finish(id, {State::kRunning}, f));
    return id;
  };
  for (const auto& [from, from_name] : enum_names(State{})) {
    {
      const auto id = job_in(from);
      const auto t = store::transition(Action::kCancel, from);
      State st;
      const auto out = s.request_cancel(id, &st);
      switch (t.effect) {
        case Effect::kFinish:
          EXPECT_EQ(out, store::CancelOutcome::kCancelledQueued) << from_name;
          break;
        case Effect::kRequestCancel:
          EXPECT_EQ(out, store::CancelOutcome::kRequested) << from_name;
          EXPECT_TRUE(s.job(id)->cancel_requested);
          break;
        default:
          EXPECT_EQ(out, store::CancelOutcome::kTerminal) << from_name;
      }
      EXPECT_EQ(st, t.to) << from_name;
      EXPECT_EQ(s.job(id)->state, t.to) << from_name;
    }
    {
      const auto id = job_in(from);
      const auto t = store::transition(Action::kResume, from);
      State st;
      const auto out = s.resume(id, &st);
      EXPECT_EQ(out, t.effect == Effect::kRequeue ? store::ResumeOutcome::kQueued
                                                  : store::ResumeOutcome::kNotResumable)
          << from_name;
      EXPECT_EQ(st, t.to) << from_name;
      EXPECT_EQ(s.job(id)->state, t.to) << from_name;
      EXPECT_EQ(s.job(id)->attempt, t.effect == Effect::kRequeue ? 1 : 0) << from_name;
    }
    {
      const auto id = job_in(from);
      const auto t = store::transition(Action::kDelete, from);
      State st;
      const auto out = s.delete_job(id, &st);
      EXPECT_EQ(st, from) << from_name;
      EXPECT_EQ(out, t.effect == Effect::kRemove ? store::DeleteOutcome::kDeleted
                                                 : store::DeleteOutcome::kNotTerminal)
          << from_name;
      EXPECT_EQ(s.job(id).has_value(), t.effect != Effect::kRemove) << from_name;
    }
  }
  fs::remove_all(d);
}

// The job record's fields, in order, with the values of the columns they come from.
TEST(Store, JobRecordHasEveryColumnInOrder) {
  const fs::path d = fresh_dir("record");
  store::Store s(d);
  const auto id = s.create_job(sample_spec(10), std::nullopt, "").id;
  ASSERT_TRUE(s.mark_running(id));
  s.set_pid(id, 4242);
  store::Finish f;
  f.state = State::kFailed;
  f.error = "it broke";
  f.exit_status = 3;
  f.log_tail = "last line";
  f.summary = json{{"loss", 0.5}};
  ASSERT_TRUE(s.finish(id, {State::kRunning}, f));
  const auto job = s.job(id);
  ASSERT_TRUE(job);
  const json j = job->to_json();
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"id", "kind", "name", "state", "created_at",
                                            "queued_at", "started_at", "finished_at", "progress",
                                            "attempt", "pid", "exit_status", "signal", "error",
                                            "log_tail", "cancel_requested", "resume_from",
                                            "checkpoint", "summary", "spec"}));
  EXPECT_EQ(j["id"], id);
  EXPECT_EQ(j["kind"], "assets.sample");
  EXPECT_EQ(j["state"], "failed");
  EXPECT_EQ(j["pid"], 4242);
  EXPECT_EQ(j["exit_status"], 3);
  EXPECT_TRUE(j["signal"].is_null());
  EXPECT_EQ(j["error"], "it broke");
  EXPECT_EQ(j["log_tail"], "last line");
  EXPECT_EQ(j["cancel_requested"], false);
  EXPECT_EQ(j["progress"], json::parse(R"({"fraction": 0.0, "message": "", "eta_s": null})"));
  EXPECT_EQ(j["summary"], *f.summary);
  EXPECT_EQ(j["spec"], sample_spec(10).to_json());
  EXPECT_EQ(j["started_at"], *job->started_at);
  EXPECT_EQ(job->to_json_text(), j.dump());
  // A job listed is the same record.
  std::int64_t total = 0;
  const auto listed = s.list_jobs({}, &total);
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_EQ(listed[0].to_json_text(), job->to_json_text());
  fs::remove_all(d);
}

// The handlers, not the store, say where a snapshot's payload is served.
TEST(Store, SnapshotUrlsComeFromTheHandlers) {
  EXPECT_EQ(api::snapshot_url(3, 9, "cloud", "pair"), "/api/jobs/3/clouds/9");
  EXPECT_EQ(api::snapshot_url(3, 9, "frame", "cam front/1"),
            "/api/jobs/3/frames/latest?name=cam%20front%2F1");
  EXPECT_FALSE(api::snapshot_url(3, 9, "plot", "loss"));
  EXPECT_EQ(api::job_url(5), "/api/jobs/5");
  EXPECT_EQ(api::artifact_url(5, "checkpoints/latest.pt"),
            "/api/jobs/5/artifacts/checkpoints/latest.pt");
  store::SnapshotInfo info;
  info.id = 9;
  info.job_id = 3;
  info.kind = "cloud";
  info.name = "pair";
  EXPECT_FALSE(info.to_json().contains("url"));
  const json shown = api::snapshot_json(info);
  EXPECT_EQ(shown.dump(), R"({"sid":9,"kind":"cloud","name":"pair","step":0,"mime":"","size":0,)"
                          R"("time":0.0,"url":"/api/jobs/3/clouds/9"})");
  json event = info.to_json();  // a snapshot event's data as stored
  api::add_snapshot_url(3, &event);
  EXPECT_EQ(event, shown);
  api::add_snapshot_url(3, &event);  // events of older servers carry the URL already
  EXPECT_EQ(event, shown);
  json odd = {{"kind", "cloud"}};
  api::add_snapshot_url(3, &odd);
  EXPECT_FALSE(odd.contains("url"));
}

TEST(Store, JobWriterCommitsThousandsOfMetricsPerSecondInBatches) {
  const fs::path d = fresh_dir("writer");
  store::Store s(d);
  const auto id = s.create_job(sample_spec(10), std::nullopt, "").id;
  ASSERT_TRUE(s.mark_running(id));
  constexpr int kRows = 30000;
  const auto t0 = std::chrono::steady_clock::now();
  {
    store::JobWriter w(s, id);
    for (int i = 0; i < kRows; ++i) w.metric(i / 3, i % 3 ? "loss" : "lr", i * 0.5);
    w.progress(0.5, "half", 3.0);
    w.log("a line");
    w.log("invalid UTF-8 \xff\xfe survives");
    // Committed while the job goes on: a reader sees rows before the job ends.
    EXPECT_TRUE([&] {
      for (int i = 0; i < 100; ++i) {
        if (!s.metrics(id, {}).empty()) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      return false;
    }());
    store::Finish f;
    f.state = State::kSucceeded;
    f.exit_status = 0;
    EXPECT_TRUE(w.finish(f));
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(secs, 10.0) << kRows << " metrics took " << secs << " s";
  store::MetricQuery q;
  q.limit = kRows + 10;
  const auto rows = s.metrics(id, q);
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(kRows));
  for (int i = 0; i < kRows; ++i) {
    ASSERT_EQ(rows[i].step, i / 3);
    ASSERT_DOUBLE_EQ(rows[i].value, i * 0.5);
  }
  const auto series = s.series(id);
  ASSERT_EQ(series.size(), 2u);
  EXPECT_EQ(series[0].name, "loss");
  EXPECT_EQ(series[0].count, kRows * 2 / 3);
  EXPECT_EQ(series[1].count, kRows / 3);
  const auto job = s.job(id);
  EXPECT_EQ(job->state, State::kSucceeded);
  EXPECT_DOUBLE_EQ(job->progress.fraction, 1.0);
  // The state event is the last one: a tailing reader that sees it has seen everything.
  const auto events = s.events_after(id, 0, kRows + 100);
  std::vector<std::string> lines;
  for (const auto& e : events)
    if (e.type == "log") lines.push_back(e.data["line"]);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[1].rfind("invalid UTF-8 ", 0), 0u);
  EXPECT_EQ(events.back().type, "state");
  EXPECT_EQ(events.back().data["state"], "succeeded");
  fs::remove_all(d);
}

TEST(RequestGuard, BoundsJsonDepthAndWidth) {
  EXPECT_EQ(api::parse_json_body(R"({"a": [1, {"b": "]]]"}]})")["a"][1]["b"], "]]]");
  std::string ok(64, '['), deep(65, '[');
  ok += std::string(64, ']');
  deep += std::string(65, ']');
  EXPECT_NO_THROW(api::parse_json_body(ok));
  EXPECT_THROW(api::parse_json_body(deep), api::ApiError);
  EXPECT_THROW(api::parse_json_body(std::string(100000, '[')), api::ApiError);
  // Brackets inside strings do not count; escaped quotes do not end a string.
  EXPECT_NO_THROW(api::parse_json_body("{\"s\": \"" + std::string(500, '[') + "\\\"\"}"));
  std::string wide = "{";
  for (int i = 0; i < 1001; ++i) wide += (i ? ",\"k" : "\"k") + std::to_string(i) + "\":0";
  EXPECT_THROW(api::parse_json_body(wide + "}"), api::ApiError);
  try {
    api::parse_json_body("{\"a\": ");
    FAIL();
  } catch (const api::ApiError& e) {
    EXPECT_EQ(e.status(), 400);
  }
  EXPECT_THROW(api::parse_json_body(" \n "), api::ApiError);
  EXPECT_EQ(api::canonical_hash(json::parse(R"({"a":1,"b":[2]})")),
            api::canonical_hash(json::parse(R"({ "b": [2], "a": 1 })")));
  EXPECT_NE(api::canonical_hash(json::parse(R"({"a":1})")),
            api::canonical_hash(json::parse(R"({"a":2})")));
}

TEST(RequestGuard, ResolvesPathsOnlyInsideTheBase) {
  const fs::path d = fresh_dir("paths");
  fs::create_directories(d / "base/sub");
  fs::create_directories(d / "base2");
  write_file_atomic(d / "base/sub/f.txt", "x");
  write_file_atomic(d / "secret.txt", "s");
  fs::create_symlink(d / "secret.txt", d / "base/link.txt");
  fs::create_symlink(d / "base/sub/f.txt", d / "base/inner.txt");
  EXPECT_TRUE(api::resolve_inside(d / "base", "sub/f.txt"));
  EXPECT_TRUE(api::resolve_inside(d / "base", "inner.txt")) << "a link that stays inside is fine";
  EXPECT_TRUE(api::resolve_inside(d / "base", "not/yet/there.png"));
  for (const char* bad : {"../secret.txt", "sub/../../secret.txt", "/etc/passwd", "", ".",
                          "sub//f.txt", "sub/./f.txt", "link.txt", "..", "a\\b"})
    EXPECT_FALSE(api::resolve_inside(d / "base", bad)) << bad;
  EXPECT_FALSE(api::resolve_inside(d / "base", "../base2/x")) << "sibling with a common prefix";
  EXPECT_FALSE(api::resolve_inside(d / "base", std::string("a\0b", 3)));
  fs::remove_all(d);
}

TEST(RequestGuard, ParsesIdsAndIntegerParameters) {
  EXPECT_EQ(api::parse_id("42", "id"), 42);
  for (const char* bad : {"", "0", "-1", "01", "1e3", "abc", "12 ", "99999999999999999999"})
    EXPECT_THROW(api::parse_id(bad, "id"), api::ApiError) << bad;
  EXPECT_EQ(api::parse_int_param("-5", "x", -10, 10), -5);
  EXPECT_THROW(api::parse_int_param("11", "x", -10, 10), api::ApiError);
  EXPECT_THROW(api::parse_int_param("9999999999999999999999", "x", 0, 10), api::ApiError);
  EXPECT_THROW(api::parse_int_param("-", "x", -10, 10), api::ApiError);
}

TEST(SseParser, FollowsTheEventStreamFormat) {
  std::vector<client::SseEvent> got;
  client::SseParser p([&](const client::SseEvent& e) {
    got.push_back(e);
    return true;
  });
  const std::string stream =
      "retry: 2000\n\n: comment\n\nid: 7\nevent: metric\ndata: {\"a\":1}\n\n"
      "id: 8\r\ndata: line one\r\ndata: line two\r\n\r\nevent: state\ndata:x\n\n";
  // Fed in three-byte pieces: events split across chunks come out whole.
  for (std::size_t i = 0; i < stream.size(); i += 3)
    ASSERT_TRUE(p.feed(stream.data() + i, std::min<std::size_t>(3, stream.size() - i)));
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].id, "7");
  EXPECT_EQ(got[0].type, "metric");
  EXPECT_EQ(got[0].data, "{\"a\":1}");
  EXPECT_EQ(got[1].type, "message");
  EXPECT_EQ(got[1].data, "line one\nline two");
  EXPECT_EQ(got[2].data, "x");
  EXPECT_EQ(p.last_id(), "8");
}

}  // namespace
}  // namespace reorient
