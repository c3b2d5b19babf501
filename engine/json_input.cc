#include "engine/json_input.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <set>
#include <vector>

namespace saa::engine {
namespace {

using nlohmann::json;

std::string Pointer(const std::vector<std::string>& parts) {
  std::string out;
  for (const std::string& p : parts) out = AppendPointerToken(out, p);
  return out.empty() ? "/" : out;
}

std::string MiB(std::size_t bytes) { return std::to_string(bytes >> 20) + " MiB"; }

// A first pass over the text that builds nothing: it tracks where it is (as a JSON pointer)
// so that the rules nlohmann::json does not enforce can be reported at their place. The
// document is parsed into a DOM only once it has passed, so the DOM parser never meets a
// depth that would exhaust the stack of a later recursive walk (dump, copy, compare).
class StrictChecker final : public nlohmann::json_sax<json> {
 public:
  explicit StrictChecker(int max_depth) : max_depth_(max_depth) {}

  bool null() override { return Value(); }
  bool boolean(bool) override { return Value(); }
  bool number_integer(number_integer_t) override { return Value(); }
  bool number_unsigned(number_unsigned_t) override { return Value(); }
  bool number_float(number_float_t, const string_t&) override { return Value(); }
  bool string(string_t&) override { return Value(); }
  bool binary(binary_t&) override { return Value(); }
  bool start_object(std::size_t) override { return Open(true); }
  bool key(string_t& k) override {
    Frame& f = frames_.back();
    if (!f.keys.insert(k).second) return Fail(Here(k), "duplicate key (each key may appear once in an object)");
    f.key = k;
    return true;
  }
  bool end_object() override { return Close(); }
  bool start_array(std::size_t) override { return Open(false); }
  bool end_array() override { return Close(); }
  bool parse_error(std::size_t, const std::string& last_token, const nlohmann::json::exception& ex) override {
    if (ex.id == 406) {  // out_of_range.406: a number literal beyond a double
      std::string where = frames_.empty() ? "/" : Pointer(Path(true));
      return Fail(where + " = " + last_token, "number out of range (a double holds magnitudes up to 1.8e308)");
    }
    return Fail("", std::string("invalid JSON: ") + ex.what());
  }

  const std::string& error() const { return error_; }

 private:
  struct Frame {
    bool object = false;
    std::size_t index = 0;  // arrays: elements seen so far
    std::string key;        // objects: the current key
    std::set<std::string> keys;
  };

  // The path to the value being read now (`current`: including the frame's current key/index).
  std::vector<std::string> Path(bool current) const {
    std::vector<std::string> parts;
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      if (i + 1 == frames_.size() && !current) break;
      parts.push_back(frames_[i].object ? frames_[i].key : std::to_string(frames_[i].index));
    }
    return parts;
  }
  std::string Here(const std::string& key) const {
    std::vector<std::string> parts = Path(false);
    parts.push_back(key);
    return Pointer(parts);
  }
  bool Value() {
    if (!frames_.empty() && !frames_.back().object) ++frames_.back().index;
    return true;
  }
  bool Open(bool object) {
    if (static_cast<int>(frames_.size()) >= max_depth_) {
      return Fail(Pointer(Path(true)), "nested deeper than " + std::to_string(max_depth_) + " levels");
    }
    frames_.push_back(Frame{object, 0, {}, {}});
    return true;
  }
  bool Close() {
    frames_.pop_back();
    return Value();
  }
  bool Fail(const std::string& where, const std::string& rule) {
    if (error_.empty()) error_ = where.empty() ? rule : where + ": " + rule;
    return false;
  }

  int max_depth_;
  std::vector<Frame> frames_;
  std::string error_;
};

}  // namespace

std::string AppendPointerToken(const std::string& pointer, std::string_view token) {
  std::string out = pointer + "/";
  for (char c : token) {  // RFC 6901 escaping
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

json ParseJsonStrictly(std::string_view text, const std::string& source, const JsonLimits& limits) {
  if (text.size() > limits.max_bytes) {
    throw InputError(source + ": " + std::to_string(text.size()) + " bytes, larger than the " + MiB(limits.max_bytes) +
                     " limit for " + std::string(limits.what));
  }
  if (text.substr(0, 3) == "\xEF\xBB\xBF") {
    throw InputError(source + ": starts with a UTF-8 byte-order mark; JSON (RFC 8259) must not: save it without one");
  }
  StrictChecker checker(limits.max_depth);
  if (!json::sax_parse(text.begin(), text.end(), &checker) || !checker.error().empty()) {
    throw InputError(source + ": " + (checker.error().empty() ? "invalid JSON" : checker.error()));
  }
  return json::parse(text.begin(), text.end());
}

std::string ReadTextFile(const std::string& path, std::size_t max_bytes, std::string_view what) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) == 0 && S_ISDIR(st.st_mode)) {
    ::close(fd);
    throw InputError(path + ": is a directory, not a file");
  }
  std::string text;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      throw InputError(path + ": read failed: " + std::strerror(e));
    }
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
    if (text.size() > max_bytes) {
      ::close(fd);
      throw InputError(path + ": larger than the " + MiB(max_bytes) + " limit for " + std::string(what));
    }
  }
  ::close(fd);
  return text;
}

json ReadJsonFile(const std::string& path, const JsonLimits& limits) {
  return ParseJsonStrictly(ReadTextFile(path, limits.max_bytes, limits.what), path, limits);
}

}  // namespace saa::engine
