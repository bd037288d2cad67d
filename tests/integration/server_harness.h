// Runs the real `terrain-lod serve` as a child process and talks to it with curl, as a user or an
// operator would: start on a free port with a temp data dir, wait for /healthz, kill -9, restart.
#pragma once

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <netinet/in.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace harness {

namespace fs = std::filesystem;

inline int free_port() {
    const int s = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
    ::close(s);
    return ntohs(a.sin_port);
}

inline std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

inline std::string shell_quote(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

inline std::set<std::string> listing(const fs::path& root) {
    std::set<std::string> out;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(root, ec); it != fs::recursive_directory_iterator(); it.increment(ec))
        out.insert(fs::relative(it->path(), root).string());
    return out;
}

struct Response {
    int status = 0;
    std::string body;
    std::string headers;  // raw header block, lower-cased names
    std::string header(const std::string& name) const {
        std::istringstream in(headers);
        std::string line;
        while (std::getline(in, line)) {
            const size_t colon = line.find(':');
            if (colon == std::string::npos) continue;
            std::string k = line.substr(0, colon);
            for (char& c : k) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
            if (k == name) {
                std::string v = line.substr(colon + 1);
                while (!v.empty() && (v.back() == '\r' || v.back() == ' ')) v.pop_back();
                while (!v.empty() && v.front() == ' ') v.erase(0, 1);
                return v;
            }
        }
        return "";
    }
    nlohmann::json json() const { return nlohmann::json::parse(body, nullptr, false); }
};

class Server {
public:
    fs::path work, data;
    int port = 0;
    pid_t pid = -1;
    std::vector<std::string> extra;

    explicit Server(std::vector<std::string> extra_args = {}) : extra(std::move(extra_args)) {
        static int n = 0;
        work = fs::temp_directory_path() / ("terrain-it-" + std::to_string(::getpid()) + "-" + std::to_string(n++));
        fs::remove_all(work);
        data = work / "data";
        fs::create_directories(data);
    }
    ~Server() {
        kill9();
        std::error_code ec;
        fs::remove_all(work, ec);
    }

    // Starts (or restarts) on a new free port; true once /healthz answers.
    bool start() {
        port = free_port();
        std::vector<std::string> args = {TERRAIN_CLI, "serve", "--data", data.string(), "--port", std::to_string(port),
                                         "--idle-timeout", "1"};
        args.insert(args.end(), extra.begin(), extra.end());
        pid = ::fork();
        if (pid == 0) {
            const std::string log = (work / "server.log").string();
            FILE* f = std::fopen(log.c_str(), "a");
            if (f) {
                ::dup2(fileno(f), 1);
                ::dup2(fileno(f), 2);
            }
            std::vector<char*> argv;
            for (auto& a : args) argv.push_back(a.data());
            argv.push_back(nullptr);
            ::execv(argv[0], argv.data());
            std::_Exit(127);
        }
        for (int i = 0; i < 200; ++i) {
            if (get("/healthz").status == 200) return true;
            std::this_thread::sleep_for(std::chrono::milliseconds(25));
        }
        return false;
    }
    void kill9() {
        if (pid <= 0) return;
        ::kill(pid, SIGKILL);
        ::waitpid(pid, nullptr, 0);
        pid = -1;
    }
    // SIGTERM and wait: the graceful stop.
    int terminate() {
        if (pid <= 0) return -1;
        ::kill(pid, SIGTERM);
        int status = 0;
        ::waitpid(pid, &status, 0);
        pid = -1;
        return status;
    }
    std::string url(const std::string& path) const { return "http://127.0.0.1:" + std::to_string(port) + path; }

    // curl with the given extra arguments (already quoted where needed).
    Response curl(const std::string& args) const {
        static int n = 0;
        const fs::path body = work / ("body-" + std::to_string(n)), head = work / ("head-" + std::to_string(n++));
        const std::string cmd = "curl -s --path-as-is --max-time 20 -o " + shell_quote(body.string()) + " -D " +
                                shell_quote(head.string()) + " -w '%{http_code}' " + args;
        Response r;
        FILE* p = ::popen(cmd.c_str(), "r");
        if (!p) return r;
        char buf[64] = {0};
        const size_t got = std::fread(buf, 1, sizeof buf - 1, p);
        ::pclose(p);
        buf[got] = 0;
        r.status = std::atoi(buf);
        r.body = slurp(body);
        r.headers = slurp(head);
        std::error_code ec;
        fs::remove(body, ec);
        fs::remove(head, ec);
        return r;
    }
    Response get(const std::string& path, const std::string& args = "") const { return curl(args + " " + shell_quote(url(path))); }
    Response post_file(const std::string& path, const fs::path& file, const std::string& args = "") const {
        return curl("-X POST -H 'Content-Type: application/octet-stream' --data-binary @" + shell_quote(file.string()) + " " +
                    args + " " + shell_quote(url(path)));
    }
    fs::path write(const std::string& name, const std::string& bytes) const {
        const fs::path p = work / name;
        std::ofstream(p, std::ios::binary) << bytes;
        return p;
    }
    bool pipeline_wired() const { return get("/readyz").json().value("pipeline", false); }
};

// Polls a job (its URL path) until it leaves queued/running or `seconds` pass; its last state.
inline nlohmann::json wait_job(const Server& s, const std::string& job, double seconds) {
    nlohmann::json j;
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
        j = s.get(job).json();
        const std::string st = j.value("state", "");
        if (st != "queued" && st != "running") break;
        std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return j;
}

}  // namespace harness
