// Test helpers for the job service: a small HTTP client (http_client.cpp, over cpp-httplib's client), an
// in-process service on a free loopback port with a temporary data dir, and polling helpers.
#pragma once
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "api.hpp"
#include "http_server.hpp"
#include "worker_pool.hpp"

namespace snowsph::test {

using nlohmann::json;
namespace fs = std::filesystem;

struct HttpReply {
  int status = 0;  // 0: no response (connection failed)
  std::string body;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string header(const std::string& lower) const {
    const auto it = headers.find(lower);
    return it == headers.end() ? "" : it->second;
  }
  json j() const { return json::parse(body); }
};

class Client {
public:
  explicit Client(int port, std::string host = "127.0.0.1");
  ~Client();
  HttpReply get(const std::string& path, const std::map<std::string, std::string>& headers = {});
  HttpReply post(const std::string& path, const std::string& body, const std::map<std::string, std::string>& headers = {});
  HttpReply del(const std::string& path, const std::map<std::string, std::string>& headers = {});
  HttpReply request(const std::string& method, const std::string& path, const std::string& body,
                    const std::map<std::string, std::string>& headers);

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Small scenes (seconds of wall time at most on one thread).
inline const char* kTinyScene = R"({"preset":"dambreak-2d","end_time":0.05,"resolution":{"dx":0.005}})";
inline std::string scene_with_end_time(double end_time) {
  return R"({"preset":"dambreak-2d","end_time":)" + std::to_string(end_time) + R"(,"resolution":{"dx":0.005}})";
}

fs::path make_temp_dir(const std::string& tag);

struct ServiceOptions {
  int workers = 1;
  bool start_workers = true;
  std::string token;
  std::int64_t max_particles = 5'000'000;
  std::int64_t max_queue = 100;
  std::size_t max_body = 1 << 20;
};

class TestService {
public:
  explicit TestService(ServiceOptions o = {});
  ~TestService();
  Client client() const { return Client(port); }
  service::ServiceConfig cfg;
  std::shared_ptr<store::JobStore> store;
  std::unique_ptr<service::WorkerPool> pool;
  std::unique_ptr<service::Api> api;
  std::unique_ptr<service::HttpServer> http;
  std::thread server;
  int port = 0;
  fs::path dir;
};

// Polls GET /jobs/{id} until its status is one of `wanted` (comma-separated) or the timeout passes; returns
// the last status info (check its "status").
json wait_for_status(Client& c, const std::string& id, const std::string& wanted, double timeout_s);
// Submits and expects 201; returns the job id.
std::string submit(Client& c, const std::string& body, const std::map<std::string, std::string>& headers = {});

}  // namespace snowsph::test
