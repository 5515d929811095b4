// The HTTP front of the service: cpp-httplib (this pair of files is the only place that includes it) turned
// into Api::handle calls on plain structs. Downloads are streamed from disk with a content provider.
#pragma once
#include <memory>
#include <string>

#include "api.hpp"

namespace snowsph::service {

class HttpServer {
public:
  HttpServer(Api& api, const ServiceConfig& cfg);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds host:port (port 0: any free port) and returns the bound port; throws std::runtime_error on failure.
  int bind(const std::string& host, int port);
  // Serves until stop(); returns false if the server could not run.
  bool listen();
  void stop();
  bool is_running() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace snowsph::service
