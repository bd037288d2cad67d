// The build job queue: states, stage timings, cancellation, failure messages, persistence.
#include <gtest/gtest.h>

#include <thread>

#include "service/jobs.h"
#include "test_util.h"

using namespace terrain::service;
using namespace test_util;

static JobRecord job_for(const std::string& tag) {
    JobRecord j;
    j.id = new_id();
    j.terrain_id = tag.size() == 32 ? tag : new_id();
    return j;
}

TEST(Jobs, RunsRecordsStagesAndPersists) {
    TempDir d("jobs");
    Storage s(d.str());
    JobQueue q(s, 1, [](const JobRecord&, const JobQueue::Report& report, const std::atomic<bool>&) {
        report("ingest", 0.1);
        report("triangulate", 0.4);
        report("tile", 0.9);
    });
    JobRecord j = job_for("");
    q.submit(j);
    ASSERT_TRUE(q.wait_idle(10));
    const JobRecord r = *q.get(j.id);
    EXPECT_EQ(r.state, "done");
    EXPECT_DOUBLE_EQ(r.progress, 1.0);
    ASSERT_EQ(r.stage_seconds.size(), 3u);
    EXPECT_EQ(r.stage_seconds[0].first, "ingest");
    EXPECT_EQ(r.stage_seconds[2].first, "tile");
    EXPECT_GE(r.finished_at, r.started_at);
    EXPECT_GE(r.started_at, r.queued_at);
    const auto disk = s.read_json(s.job_path(j.id));
    ASSERT_TRUE(disk);
    EXPECT_EQ((*disk)["state"], "done");
    EXPECT_EQ(JobRecord::from_json(*disk).stage_seconds.size(), 3u);
    EXPECT_EQ(q.count_by_state()["done"], 1);
}

TEST(Jobs, FailureKeepsTheMessage) {
    TempDir d("jobs-fail");
    Storage s(d.str());
    JobQueue q(s, 1, [](const JobRecord&, const JobQueue::Report&, const std::atomic<bool>&) {
        throw std::runtime_error("upload.las: header declares 10 points, file holds 3");
    });
    JobRecord j = job_for("");
    q.submit(j);
    ASSERT_TRUE(q.wait_idle(10));
    EXPECT_EQ(q.get(j.id)->state, "failed");
    EXPECT_EQ(s.read_json(s.job_path(j.id))->value("error", ""), "upload.las: header declares 10 points, file holds 3");
}

TEST(Jobs, CancelQueuedAndRunning) {
    TempDir d("jobs-cancel");
    Storage s(d.str());
    std::atomic<bool> started{false};
    JobQueue q(s, 1, [&](const JobRecord&, const JobQueue::Report& report, const std::atomic<bool>& cancelled) {
        started = true;
        report("simplify", 0.5);
        while (!cancelled) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        throw JobCancelled();
    });
    JobRecord running = job_for(""), waiting = job_for("");
    q.submit(running);
    q.submit(waiting);
    while (!started) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    EXPECT_EQ(q.cancel(waiting.id)->state, "cancelled");  // never started
    EXPECT_EQ(q.cancel(running.id)->state, "running");   // flag set; stops cooperatively
    ASSERT_TRUE(q.wait_idle(10));
    EXPECT_EQ(q.get(running.id)->state, "cancelled");
    EXPECT_EQ(q.get(running.id)->stage_seconds.size(), 1u);
    EXPECT_EQ(s.read_json(s.job_path(waiting.id))->value("state", ""), "cancelled");
    EXPECT_FALSE(q.cancel(new_id()));
}

TEST(Jobs, ShutdownLeavesRunningJobsQueuedOnDisk) {
    TempDir d("jobs-stop");
    Storage s(d.str());
    std::atomic<bool> started{false};
    JobRecord j = job_for("");
    {
        JobQueue q(s, 1, [&](const JobRecord&, const JobQueue::Report&, const std::atomic<bool>& cancelled) {
            started = true;
            while (!cancelled) std::this_thread::sleep_for(std::chrono::milliseconds(1));
            throw JobCancelled();
        });
        q.submit(j);
        while (!started) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        q.shutdown();
    }
    EXPECT_EQ(s.read_json(s.job_path(j.id))->value("state", ""), "queued");
}
