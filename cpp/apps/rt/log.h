// Structured log lines on stderr: "pathformer_rt t=<s> level=<l> event=<e> key=value ...".
// One fprintf per line (stderr is unbuffered; a single call keeps lines from interleaving).
#pragma once

#include <chrono>
#include <cstdio>
#include <sstream>
#include <string>

namespace pathformer::rt {

class LogLine {
 public:
  LogLine(const char* level, const char* event) {
    const double t = std::chrono::duration<double>(
                         std::chrono::system_clock::now().time_since_epoch()).count();
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.3f", t);
    os_ << "pathformer_rt t=" << buf << " level=" << level << " event=" << event;
  }
  ~LogLine() {
    os_ << '\n';
    const std::string s = os_.str();
    std::fputs(s.c_str(), stderr);
  }
  template <typename T>
  LogLine& kv(const char* key, const T& value) {
    os_ << ' ' << key << '=' << value;
    return *this;
  }
  // Quoted value (spaces / '=' inside stay readable and parseable).
  LogLine& str(const char* key, const std::string& value) {
    os_ << ' ' << key << "=\"";
    for (char c : value) os_ << (c == '"' ? '\'' : (c == '\n' ? ' ' : c));
    os_ << '"';
    return *this;
  }

 private:
  std::ostringstream os_;
};

}  // namespace pathformer::rt
