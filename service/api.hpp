// The HTTP API of `snowsph serve` on plain structs: a Request goes in, a Response comes out. Nothing here knows
// about sockets or cpp-httplib (http_server.cpp is the only file that does), so tests can drive the handlers
// directly. Api::handle is the one place where exceptions become RFC 7807 problem+json responses.
#pragma once
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <regex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "snowsph/store/job_store.hpp"

namespace snowsph::service {

class WorkerPool;

struct Request {
  std::string method;                         // "GET", "POST", "DELETE", "HEAD"
  std::string path;                           // decoded path, no query string
  std::map<std::string, std::string> params;  // query parameters
  std::map<std::string, std::string> headers; // header names in lower case
  std::string body;
  std::string header(const std::string& lower_name) const;
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::vector<std::pair<std::string, std::string>> headers;
  std::string body;
  std::filesystem::path file;  // when set, the body is this file, streamed from disk (body is ignored)
  std::int64_t file_bytes = 0;
  std::string header(const std::string& name) const;  // "" when absent
};

// Thrown by handlers; Api::handle turns it into application/problem+json.
struct ApiError : std::runtime_error {
  ApiError(int status, std::string title, const std::string& detail, nlohmann::json errors = nullptr)
      : std::runtime_error(detail), status(status), title(std::move(title)), errors(std::move(errors)) {}
  int status;
  std::string title;
  nlohmann::json errors;  // 422: [{pointer, value, message}]
  std::vector<std::pair<std::string, std::string>> headers;  // e.g. Retry-After
};

// problem+json body and status for an error (also used by the HTTP layer for its own 4xx such as 413).
Response problem_response(int status, const std::string& title, const std::string& detail,
                          const nlohmann::json& errors = nullptr);
const char* status_title(int status);

struct ServiceConfig {
  std::filesystem::path data_dir = "var";
  std::filesystem::path scenes_dir;  // presets: every <name>.json
  std::filesystem::path web_dir;     // the page: index.html and its files
  std::string host = "127.0.0.1";
  int port = 8080;
  int workers = 1;
  int threads_per_job = 1;
  std::size_t max_body_bytes = 1 << 20;  // 413 above
  std::int64_t max_particles = 5'000'000;  // 422 above (fluid + boundary)
  std::int64_t max_queue = 100;            // 503 + Retry-After when this many jobs wait
  std::string token;                       // non-empty: mutating requests need "Authorization: Bearer <token>"
  int http_threads = 8;
};

// One route: method, OpenAPI path template (e.g. /jobs/{jobId}) and the regex that matches it.
struct Route {
  std::string method;
  std::string path_template;
  std::regex pattern;
  std::function<Response(const Request&, const std::smatch&)> handler;
};

class Api {
public:
  // store: shared by the HTTP threads (JobStore serialises its calls). pool: may be null (no workers: jobs
  // stay queued), which tests use to look at accepted jobs.
  Api(ServiceConfig config, std::shared_ptr<store::JobStore> store, WorkerPool* pool);

  // Never throws: every failure becomes a problem+json response.
  Response handle(const Request& req);

  // The routes, for the OpenAPI cross-check. Static files of the page are served for GET paths that match none.
  std::vector<std::pair<std::string, std::string>> route_list() const;  // (method, path template)
  const ServiceConfig& config() const { return cfg_; }

  // Builds the normalised scenario for a request body (preset + merge patch, validation, particle cap).
  // Throws ApiError (400 / 422). Returns {resolved scenario (preset applied: what the job runs), the parser's
  // normalised form with every default}.
  std::pair<nlohmann::json, nlohmann::json> prepare_scenario(const std::string& body) const;

private:
  Response dispatch(const Request& req);
  void check_auth(const Request& req) const;

  Response get_root(const Request&);
  Response get_api(const Request&);
  Response get_openapi(const Request&);
  Response get_conformance(const Request&);
  Response get_processes(const Request&);
  Response get_process(const Request&);
  Response post_execution(const Request&);
  Response get_jobs(const Request&);
  Response get_job(const Request&, const std::string& id);
  Response delete_job(const Request&, const std::string& id);
  Response get_results(const Request&, const std::string& id);
  Response get_result_file(const Request&, const std::string& id, const std::string& file);
  Response get_health(const Request&);
  Response get_metrics(const Request&);
  std::optional<Response> static_file(const Request& req) const;

  nlohmann::json status_info(const store::JobRecord& j);
  store::JobRecord require_job(const std::string& id);
  struct JobExtras {
    double end_time_s = 0;
    std::string scene, preset;  // the scenario's name, and the preset it was made from ("" if none)
    std::optional<double> particle_steps_per_second;  // known once finished
    bool final = false;
  };
  JobExtras extras_of(const store::JobRecord& j);

  ServiceConfig cfg_;
  std::shared_ptr<store::JobStore> store_;
  WorkerPool* pool_;
  std::vector<Route> routes_;
  std::mutex cache_mutex_;
  std::map<std::string, JobExtras> extras_cache_;
};

// Presets: the scene files in a directory, by name (file stem).
std::vector<std::pair<std::string, std::filesystem::path>> list_presets(const std::filesystem::path& dir);

// Content-Type for a result file name.
std::string mime_type_for(const std::string& file);

// The OpenAPI 3 document of the API (openapi.cpp).
nlohmann::json openapi_document();

// The process description of "avalanche" with inputs generated from the scene parameter table (openapi.cpp).
nlohmann::json process_description(const std::filesystem::path& scenes_dir);

}  // namespace snowsph::service
