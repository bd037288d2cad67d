// Data dir: ids, atomic writes, and start-up recovery from the states a crash can leave.
#include <gtest/gtest.h>

#include <set>

#include <unistd.h>

#include "api/validate.h"
#include "service/storage.h"
#include "test_util.h"

using namespace terrain::service;
using namespace test_util;
using nlohmann::json;

TEST(Storage, IdsAreRandom128BitHex) {
    std::set<std::string> seen;
    for (int i = 0; i < 1000; ++i) {
        const std::string id = new_id();
        EXPECT_TRUE(terrain::api::is_valid_id(id)) << id;
        seen.insert(id);
    }
    EXPECT_EQ(seen.size(), 1000u);
}

TEST(Storage, AtomicWriteReplacesAndLeavesNoTempFile) {
    TempDir d("atomic");
    const std::string p = d.str() + "/a.json";
    write_file_atomic(p, "one");
    write_file_atomic(p, "two, longer");
    EXPECT_EQ(read(p), "two, longer");
    EXPECT_EQ(listing(d.path), std::set<std::string>{"a.json"});
    EXPECT_THROW(write_file_atomic(d.str() + "/missing/dir/a.json", "x"), std::runtime_error);
}

TEST(Storage, CreatesTheLayout) {
    TempDir d("layout");
    Storage s(d.str() + "/data");
    EXPECT_EQ(listing(d.path / "data"), (std::set<std::string>{"jobs", "terrains", "tmp", "uploads"}));
    EXPECT_EQ(s.upload_path("ab"), d.str() + "/data/uploads/ab.upload");
}

TEST(Storage, DataDirLockIsExclusiveAndNamesTheHolder) {
    TempDir d("lock");
    const std::string dir = d.str() + "/data";
    {
        const DataDirLock first(dir);
        try {
            const DataDirLock second(dir);
            ADD_FAILURE() << "a second lock on the same data dir was granted";
        } catch (const std::runtime_error& e) {
            const std::string msg = e.what();
            EXPECT_NE(msg.find("in use by another terrain-lod serve"), std::string::npos) << msg;
            EXPECT_NE(msg.find("pid " + std::to_string(::getpid())), std::string::npos) << msg;
        }
        const DataDirLock other(d.str() + "/elsewhere");  // another dir is independent
    }
    const DataDirLock again(dir);  // released with its holder
}

// Builds by hand every state a crash (kill -9, power loss after the last fsync) can leave, then
// checks what recovery keeps, re-queues, fails and removes.
TEST(Storage, RecoveryAfterACrash) {
    TempDir d("recover");
    Storage s(d.str());
    const std::string ready = new_id(), building = new_id(), too_often = new_id(), no_job = new_id(), partial = new_id(),
                      orphan = new_id();
    const std::string job_building = new_id(), job_too_often = new_id(), job_done = new_id(), job_gone = new_id();
    const std::string base = new_id(), stray_layer = new_id();
    for (const std::string& t : {ready, building, too_often, no_job}) fs::create_directories(s.terrain_dir(t));

    // A ready terrain, plus a refinement overlay renamed into place whose record update never happened.
    write(s.terrain_dir(ready) + "/base-" + base + "/layer.json", "{}");
    write(s.terrain_dir(ready) + "/layer-" + stray_layer + "/0/0/0.terrain", "half");
    s.write_json(s.terrain_record_path(ready), {{"id", ready}, {"state", "ready"}, {"base", base}, {"layers", json::array()}});
    write(s.upload_path(ready), "bytes");
    s.write_json(s.job_path(job_done), {{"id", job_done}, {"terrain_id", ready}, {"state", "done"}});

    // A build running at the crash: upload and records in place, output half-written in tmp/.
    write(s.upload_path(building), "bytes");
    s.write_json(s.terrain_record_path(building), {{"id", building}, {"state", "building"}, {"job", job_building}});
    s.write_json(s.job_path(job_building), {{"id", job_building}, {"terrain_id", building}, {"state", "running"}, {"attempts", 0}});
    write(s.tmp_dir() + "/build-" + job_building + "/0/0/0.terrain", "partial tile");

    // A build interrupted twice already (max_attempts 3): it must not crash-loop the server.
    write(s.upload_path(too_often), "bytes");
    s.write_json(s.terrain_record_path(too_often), {{"id", too_often}, {"state", "building"}, {"job", job_too_often}});
    s.write_json(s.job_path(job_too_often), {{"id", job_too_often}, {"terrain_id", too_often}, {"state", "running"}, {"attempts", 2}});

    // A job whose terrain vanished (crash between job record and terrain record).
    s.write_json(s.job_path(job_gone), {{"id", job_gone}, {"terrain_id", orphan}, {"state", "queued"}});
    write(s.upload_path(orphan), "never acknowledged");

    // A terrain record "building" without any job; a terrain dir without a record.
    s.write_json(s.terrain_record_path(no_job), {{"id", no_job}, {"state", "building"}});
    write(s.terrain_dir(partial) + "/base-x/layer.json", "{}");
    // Leftovers of atomic writes and of an upload stream.
    write(s.root() + "/jobs/.tmp-" + new_id(), "{\"id\":");
    write(s.tmp_dir() + "/upload-" + new_id(), "LASF...");

    const Storage::Recovery r = s.recover(3);

    EXPECT_EQ(r.ready_terrains, std::vector<std::string>{ready});
    EXPECT_EQ(r.requeued_jobs, std::vector<std::string>{job_building});
    EXPECT_EQ(std::set<std::string>(r.failed_jobs.begin(), r.failed_jobs.end()),
              (std::set<std::string>{job_too_often, job_gone}));

    auto state = [&](const std::string& tid) { return s.read_json(s.terrain_record_path(tid))->value("state", ""); };
    EXPECT_EQ(state(ready), "ready");
    EXPECT_EQ(state(building), "queued");
    EXPECT_EQ(state(too_often), "failed");
    EXPECT_EQ(state(no_job), "failed");
    const json requeued = *s.read_json(s.job_path(job_building));
    EXPECT_EQ(requeued["state"], "queued");
    EXPECT_EQ(requeued["attempts"], 1);
    EXPECT_NE(s.read_json(s.job_path(job_too_often))->value("error", "").find("3 times"), std::string::npos);
    EXPECT_EQ(s.read_json(s.job_path(job_done))->value("state", ""), "done");

    const std::set<std::string> left = listing(d.path);
    EXPECT_FALSE(left.count("terrains/" + partial));
    EXPECT_FALSE(left.count("terrains/" + ready + "/layer-" + stray_layer));
    EXPECT_TRUE(left.count("terrains/" + ready + "/base-" + base + "/layer.json"));
    EXPECT_FALSE(left.count("uploads/" + orphan + ".upload"));
    EXPECT_TRUE(left.count("uploads/" + building + ".upload"));
    for (const std::string& p : left) {
        EXPECT_EQ(p.find(".tmp-"), std::string::npos) << p;
        EXPECT_TRUE(p == "tmp" || p.rfind("tmp/", 0) != 0) << p;
    }
    // Recovery of a recovered dir changes nothing.
    const Storage::Recovery again = s.recover(3);
    EXPECT_TRUE(again.removed.empty());
    EXPECT_EQ(again.requeued_jobs, std::vector<std::string>{job_building});
}
