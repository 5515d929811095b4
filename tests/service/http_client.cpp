// The tests' HTTP client and in-process service (the service code itself includes cpp-httplib only in
// service/http_server.cpp; this test helper uses its client).
#include <httplib.h>

#include "service_fixture.hpp"
#include "snowsph/store/util.hpp"

namespace snowsph::test {

struct Client::Impl {
  httplib::Client cli;
  Impl(const std::string& host, int port) : cli(host, port) {
    cli.set_connection_timeout(5, 0);
    cli.set_read_timeout(20, 0);
    cli.set_write_timeout(20, 0);
    cli.set_keep_alive(true);
  }
};

Client::Client(int port, std::string host) : impl_(std::make_unique<Impl>(host, port)) {}
Client::~Client() = default;

HttpReply Client::request(const std::string& method, const std::string& path, const std::string& body,
                          const std::map<std::string, std::string>& headers) {
  httplib::Headers h;
  for (const auto& [k, v] : headers) h.emplace(k, v);
  httplib::Result r(nullptr, httplib::Error::Unknown);
  if (method == "GET") r = impl_->cli.Get(path.c_str(), h);
  else if (method == "POST") r = impl_->cli.Post(path.c_str(), h, body, "application/json");
  else if (method == "DELETE") r = impl_->cli.Delete(path.c_str(), h);
  else if (method == "PUT") r = impl_->cli.Put(path.c_str(), h, body, "application/json");
  HttpReply out;
  if (!r) {  // no HTTP answer: status 0, the client's error in the body
    out.body = httplib::to_string(r.error());
    return out;
  }
  out.status = r->status;
  out.body = r->body;
  for (const auto& [k, v] : r->headers) {
    std::string lk = k;
    for (auto& ch : lk) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    out.headers.emplace(lk, v);
  }
  return out;
}
HttpReply Client::get(const std::string& p, const std::map<std::string, std::string>& h) { return request("GET", p, "", h); }
HttpReply Client::post(const std::string& p, const std::string& b, const std::map<std::string, std::string>& h) {
  return request("POST", p, b, h);
}
HttpReply Client::del(const std::string& p, const std::map<std::string, std::string>& h) { return request("DELETE", p, "", h); }

fs::path make_temp_dir(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("snowsph-" + tag + "-" + store::new_uuid_v4().substr(0, 8));
  fs::create_directories(d);
  return d;
}

TestService::TestService(ServiceOptions o) {
  dir = make_temp_dir("svc");
  cfg.data_dir = dir;
  cfg.scenes_dir = SNOWSPH_SCENES;
  cfg.web_dir = dir / "web";  // empty: the built-in placeholder page
  cfg.workers = o.workers;
  cfg.threads_per_job = 1;
  cfg.token = o.token;
  cfg.max_particles = o.max_particles;
  cfg.max_queue = o.max_queue;
  cfg.max_body_bytes = o.max_body;
  fs::create_directories(dir / "jobs");
  store = std::make_shared<store::JobStore>((dir / "snowsph.db").string());
  pool = std::make_unique<service::WorkerPool>(
      service::WorkerOptions{dir / "snowsph.db", dir / "jobs", cfg.workers, cfg.threads_per_job});
  api = std::make_unique<service::Api>(cfg, store, o.start_workers ? pool.get() : nullptr);
  http = std::make_unique<service::HttpServer>(*api, cfg);
  port = http->bind("127.0.0.1", 0);
  if (o.start_workers) pool->start();
  server = std::thread([this] { http->listen(); });
  for (int k = 0; k < 500 && !http->is_running(); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(2));
}

TestService::~TestService() {
  http->stop();
  if (server.joinable()) server.join();
  pool->shutdown();
  store.reset();
  std::error_code ec;
  fs::remove_all(dir, ec);
}

json wait_for_status(Client& c, const std::string& id, const std::string& wanted, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  json last;
  while (true) {
    const HttpReply r = c.get("/jobs/" + id);
    if (r.status == 200) {
      last = r.j();
      const std::string s = last.value("status", "");
      if (("," + wanted + ",").find("," + s + ",") != std::string::npos) return last;
    }
    if (std::chrono::steady_clock::now() > until) return last;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

std::string submit(Client& c, const std::string& body, const std::map<std::string, std::string>& headers) {
  const HttpReply r = c.post("/jobs", body, headers);
  EXPECT_EQ(r.status, 201) << r.body;
  if (r.status != 201) return "";
  return r.j().value("jobID", "");
}

}  // namespace snowsph::test
