// The only file that includes cpp-httplib. Debian 12 ships it as a compiled library (0.11.4), so its
// compile-time macros have no effect here: the thread pool, body limit, timeouts and keep-alive are set at
// run time below. Routing is done by Api (every request is forwarded), so the routes live in one table.
#include "http_server.hpp"

#include <httplib.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <iostream>
#include <stdexcept>

namespace snowsph::service {

struct HttpServer::Impl {
  Api& api;
  httplib::Server svr;
  int listen_fd = -1;  // the listening socket, to raise its backlog after httplib's listen()
  explicit Impl(Api& a) : api(a) {}
};

namespace {

void to_httplib(const Response& in, httplib::Response& out) {
  out.status = in.status;
  for (const auto& [k, v] : in.headers) out.set_header(k, v);
  if (in.file.empty()) {
    out.set_content(in.body, in.content_type.c_str());
    return;
  }
  if (in.file_bytes <= 0) {
    out.set_content("", in.content_type.c_str());
    return;
  }
  auto stream = std::make_shared<std::ifstream>(in.file, std::ios::binary);
  if (!*stream) {
    const Response p = problem_response(404, "Result file missing", "the file is no longer on disk");
    out.status = p.status;
    out.set_content(p.body, p.content_type.c_str());
    return;
  }
  out.set_content_provider(
      static_cast<std::size_t>(in.file_bytes), in.content_type.c_str(),
      [stream](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
        char buf[64 * 1024];
        stream->clear();
        stream->seekg(static_cast<std::streamoff>(offset));
        const std::size_t n = std::min(length, sizeof buf);
        stream->read(buf, static_cast<std::streamsize>(n));
        const auto got = stream->gcount();
        if (got <= 0) return false;  // file shrank: abort the connection
        return sink.write(buf, static_cast<std::size_t>(got));
      });
}

Request from_httplib(const httplib::Request& in) {
  Request r;
  r.method = in.method;
  r.path = in.path;
  for (const auto& [k, v] : in.params) r.params.emplace(k, v);  // first value wins
  for (const auto& [k, v] : in.headers) {
    std::string lk = k;
    std::transform(lk.begin(), lk.end(), lk.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    r.headers.emplace(lk, v);
  }
  r.body = in.body;
  return r;
}

}  // namespace

HttpServer::HttpServer(Api& api, const ServiceConfig& cfg) : impl_(std::make_unique<Impl>(api)) {
  auto& svr = impl_->svr;
  const int n = std::max(2, cfg.http_threads);
  svr.new_task_queue = [n] { return new httplib::ThreadPool(static_cast<std::size_t>(n)); };
  svr.set_payload_max_length(cfg.max_body_bytes);
  // Debian's compiled httplib listens with a backlog of 5: a burst of more simultaneous connections (20
  // concurrent submissions in the tests) had some reset unanswered. Keep the listening socket to raise the
  // backlog after bind (listen() on a listening socket updates it, on Linux). SO_REUSEADDR only: httplib's
  // default SO_REUSEPORT would let a second server bind the same port.
  svr.set_socket_options([impl = impl_.get()](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    impl->listen_fd = sock;
  });
  svr.set_read_timeout(10, 0);
  svr.set_write_timeout(30, 0);
  svr.set_keep_alive_timeout(2);  // also bounds how long stop() waits for idle keep-alive connections
  svr.set_keep_alive_max_count(1000);
  svr.set_tcp_nodelay(true);
  auto forward = [this](const httplib::Request& req, httplib::Response& res) {
    to_httplib(impl_->api.handle(from_httplib(req)), res);
  };
  const std::string any = "/.*";
  svr.Get(any, forward);
  svr.Post(any, forward);
  svr.Put(any, forward);
  svr.Patch(any, forward);
  svr.Delete(any, forward);
  // Errors httplib raises itself (413 body too large, 400 bad request line, 404 no handler): problem+json too.
  svr.set_error_handler([max = cfg.max_body_bytes](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return;
    const std::string detail = res.status == 413
                                   ? "the request body is larger than this server's limit of " + std::to_string(max) + " bytes"
                                   : std::string(status_title(res.status));
    const Response p = problem_response(res.status, status_title(res.status), detail);
    res.set_content(p.body, p.content_type.c_str());
  });
  // No exception text ever reaches a client (or a header): a generic 500 problem instead.
  svr.set_exception_handler([](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      std::cerr << "snowsph serve: " << req.method << " " << req.path << ": " << e.what() << "\n";
    } catch (...) {
    }
    const Response p = problem_response(500, "Internal Server Error", "the request could not be completed");
    res.status = 500;
    res.headers.clear();
    res.set_content(p.body, p.content_type.c_str());
  });
}

HttpServer::~HttpServer() { stop(); }

int HttpServer::bind(const std::string& host, int port) {
  int bound = port;
  if (port == 0) bound = impl_->svr.bind_to_any_port(host);
  else if (!impl_->svr.bind_to_port(host, port)) bound = -1;
  if (bound <= 0) throw std::runtime_error("cannot listen on " + host + ":" + std::to_string(port) +
                                           " (address in use, or not an address of this machine)");
  if (impl_->listen_fd >= 0) ::listen(impl_->listen_fd, SOMAXCONN);
  return bound;
}

bool HttpServer::listen() { return impl_->svr.listen_after_bind(); }
void HttpServer::stop() {
  if (impl_) impl_->svr.stop();
}
bool HttpServer::is_running() const { return impl_->svr.is_running(); }

}  // namespace snowsph::service
