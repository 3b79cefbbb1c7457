#pragma once
// Headless Chromium driven over the DevTools protocol on a pipe (--remote-debugging-pipe: JSON messages
// separated by NUL bytes on file descriptors 3 and 4), so no port and no WebSocket client are needed.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace deflash::testing {

class Chromium {
 public:
  // Starts chromium with a fresh profile in `profile_dir`, one page of width x height CSS pixels.
  Chromium(const std::filesystem::path& profile_dir, int width, int height) {
    int to_browser[2], from_browser[2];
    if (::pipe(to_browser) != 0 || ::pipe(from_browser) != 0) throw std::runtime_error("pipe");
    const std::string log = (profile_dir / "chromium.log").string();
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(to_browser[0], 3);
      ::dup2(from_browser[1], 4);
      const int out = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(out, 1);
      ::dup2(out, 2);
      for (int fd = 5; fd < 1024; ++fd) ::close(fd);
      const std::string profile = "--user-data-dir=" + profile_dir.string();
      const std::string size = "--window-size=" + std::to_string(width) + "," + std::to_string(height);
      // No sandbox: tests run as root in CI. SwiftShader: WebGL without a GPU.
      std::vector<const char*> argv = {"chromium", "--headless", "--remote-debugging-pipe", "--no-sandbox",
                                       "--no-first-run", "--no-default-browser-check", "--disable-extensions",
                                       "--disable-background-networking", "--use-angle=swiftshader",
                                       "--enable-unsafe-swiftshader", "--hide-scrollbars", profile.c_str(), size.c_str(),
                                       "about:blank", nullptr};
      ::execvp("chromium", const_cast<char* const*>(argv.data()));
      ::_exit(127);
    }
    ::close(to_browser[0]);
    ::close(from_browser[1]);
    out_ = to_browser[1];
    in_ = from_browser[0];
    ::signal(SIGPIPE, SIG_IGN);
    const auto target = call("Target.createTarget", {{"url", "about:blank"}}, "", std::chrono::seconds(30));
    session_ = call("Target.attachToTarget", {{"targetId", target["targetId"]}, {"flatten", true}}, "")["sessionId"];
    call("Emulation.setDeviceMetricsOverride", {{"width", width}, {"height", height}, {"deviceScaleFactor", 1}, {"mobile", false}});
    call("Page.enable", nlohmann::json::object());
  }
  ~Chromium() {
    if (out_ >= 0) ::close(out_);
    if (in_ >= 0) ::close(in_);
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      for (int i = 0; i < 50 && ::waitpid(pid_, nullptr, WNOHANG) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(40));
      if (::waitpid(pid_, nullptr, WNOHANG) == 0) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, nullptr, 0);
      }
    }
  }
  Chromium(const Chromium&) = delete;
  Chromium& operator=(const Chromium&) = delete;

  // A command's result; throws with the protocol's error message.
  nlohmann::json call(const std::string& method, const nlohmann::json& params, const std::string& session = "\x01",
                      std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    nlohmann::json message = {{"id", ++next_id_}, {"method", method}, {"params", params}};
    const std::string session_id = session == "\x01" ? session_ : session;
    if (!session_id.empty()) message["sessionId"] = session_id;
    const std::string text = message.dump() + std::string(1, '\0');
    for (std::size_t sent = 0; sent < text.size();) {
      const ssize_t n = ::write(out_, text.data() + sent, text.size() - sent);
      if (n <= 0) throw std::runtime_error("chromium: the DevTools pipe is closed");
      sent += std::size_t(n);
    }
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const nlohmann::json reply = next_message(deadline);
      if (!reply.contains("id") || reply["id"] != next_id_) continue;  // events and other replies
      if (reply.contains("error")) throw std::runtime_error("chromium: " + method + ": " + reply["error"].dump());
      return reply["result"];
    }
  }

  void navigate(const std::string& url) { call("Page.navigate", {{"url", url}}); }

  // The value of a JavaScript expression (promises awaited); throws on a script exception.
  nlohmann::json evaluate(const std::string& expression) {
    const auto result = call("Runtime.evaluate", {{"expression", expression}, {"returnByValue", true}, {"awaitPromise", true}});
    if (result.contains("exceptionDetails")) throw std::runtime_error("chromium: " + expression + ": " + result["exceptionDetails"].dump());
    return result["result"].value("value", nlohmann::json());
  }

  // Evaluates `expression` every 50 ms until it is true; false on timeout.
  bool wait_until(const std::string& expression, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      try {
        if (evaluate("!!(" + expression + ")") == true) return true;
      } catch (const std::exception&) {
        // the page may be between documents
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  // A screenshot of the viewport, PNG bytes.
  std::string screenshot() {
    return decode_base64(call("Page.captureScreenshot", {{"format", "png"}})["data"].get<std::string>());
  }

 private:
  nlohmann::json next_message(std::chrono::steady_clock::time_point deadline) {
    for (;;) {
      if (const auto end = buffer_.find('\0'); end != std::string::npos) {
        const std::string text = buffer_.substr(0, end);
        buffer_.erase(0, end + 1);
        return nlohmann::json::parse(text);
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) throw std::runtime_error("chromium: no answer in time");
      pollfd p{in_, POLLIN, 0};
      if (::poll(&p, 1, int(left.count())) <= 0) continue;
      char chunk[1 << 16];
      const ssize_t n = ::read(in_, chunk, sizeof chunk);
      if (n <= 0) throw std::runtime_error("chromium exited (see chromium.log in the test's directory)");
      buffer_.append(chunk, std::size_t(n));
    }
  }

  static std::string decode_base64(const std::string& text) {
    std::string out;
    int value = 0, bits = 0;
    for (const char c : text) {
      int d = c >= 'A' && c <= 'Z' ? c - 'A' : c >= 'a' && c <= 'z' ? c - 'a' + 26 : c >= '0' && c <= '9' ? c - '0' + 52
            : c == '+' ? 62 : c == '/' ? 63 : -1;
      if (d < 0) continue;
      value = (value << 6) | d;
      bits += 6;
      if (bits >= 8) {
        bits -= 8;
        out += char((value >> bits) & 0xff);
      }
    }
    return out;
  }

  pid_t pid_ = -1;
  int out_ = -1, in_ = -1;
  int next_id_ = 0;
  std::string session_, buffer_;
};

}  // namespace deflash::testing
