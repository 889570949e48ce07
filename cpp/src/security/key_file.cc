#include "pathformer/security/key_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <openssl/rand.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace pathformer {
namespace {

constexpr char kHeader[] = "pathformer-hmac-sha256-v1";
constexpr size_t kMaxKeyFileBytes = 4096;

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

std::string BaseName(const std::string& path) {
  const size_t slash = path.rfind('/');
  std::string b = slash == std::string::npos ? path : path.substr(slash + 1);
  if (b.size() > 4 && b.compare(b.size() - 4, 4, ".key") == 0) b.resize(b.size() - 4);
  return b;
}

Status MakeDir(const std::string& dir) {
  // mkdir -p with 0700 for the directories it creates.
  for (size_t i = 1; i <= dir.size(); ++i) {
    if (i == dir.size() || dir[i] == '/') {
      const std::string part = dir.substr(0, i);
      if (::mkdir(part.c_str(), 0700) != 0 && errno != EEXIST) {
        return FailedPrecondition("cannot create key dir " + part + ": " + std::strerror(errno));
      }
    }
  }
  return Status::Ok();
}

Status WriteKey(const std::string& dir, const AuthKey& key) {
  Status s = MakeDir(dir);
  if (!s.ok()) return s;
  const std::string path = KeyPath(dir, key.key_id);
  const std::string tmp = dir + "/." + key.key_id + ".key." + std::to_string(::getpid()) + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW, 0600);
  if (fd < 0) return FailedPrecondition("cannot create " + tmp + ": " + std::strerror(errno));
  const std::string text = FormatKey(key);
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok || ::rename(tmp.c_str(), path.c_str()) != 0) {
    ::unlink(tmp.c_str());
    return FailedPrecondition("cannot write key file " + path + ": " + std::strerror(errno));
  }
  return Status::Ok();
}

Status NewKey(const std::string& key_id, AuthKey* key) {
  if (!ValidKeyId(key_id)) return InvalidArgument("bad key id '" + key_id + "' (expected [A-Za-z0-9_.-]{1,64})");
  key->key_id = key_id;
  if (RAND_bytes(key->secret.data(), static_cast<int>(key->secret.size())) != 1) {
    return Internal("OpenSSL RAND_bytes failed");
  }
  return Status::Ok();
}

}  // namespace

std::string KeyDir(const std::string& explicit_dir) {
  if (!explicit_dir.empty()) return explicit_dir;
  if (const char* e = std::getenv("PATHFORMER_KEYS"); e != nullptr && *e != '\0') return e;
  if (const char* e = std::getenv("PATHFORMER_CACHE"); e != nullptr && *e != '\0') return std::string(e) + "/keys";
  if (const char* h = std::getenv("HOME"); h != nullptr && *h != '\0') return std::string(h) + "/.cache/pathformer/keys";
  return "/tmp/pathformer-cache/keys";
}

std::string KeyPath(const std::string& dir, const std::string& key_id) { return dir + "/" + key_id + ".key"; }

Status ParseKey(const std::string& text, const std::string& where, AuthKey* key) {
  const std::string bad = where + ": malformed key file (expected the lines '" + kHeader + "', 'key_id ID', 'secret HEX')";
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    const size_t nl = text.find('\n', start);
    if (nl == std::string::npos) {
      lines.push_back(text.substr(start));
      break;
    }
    lines.push_back(text.substr(start, nl - start));
    start = nl + 1;
  }
  if (lines.size() != 3 || lines[0] != kHeader) return InvalidArgument(bad);
  if (lines[1].compare(0, 7, "key_id ") != 0 || lines[2].compare(0, 7, "secret ") != 0) return InvalidArgument(bad);
  const std::string id = lines[1].substr(7), hex = lines[2].substr(7);
  if (!ValidKeyId(id)) return InvalidArgument(where + ": bad key id '" + id + "'");
  if (hex.size() != 2 * kAuthSecretBytes) return InvalidArgument(where + ": secret must be 64 lowercase hex digits");
  for (size_t i = 0; i < kAuthSecretBytes; ++i) {
    const int hi = HexValue(hex[2 * i]), lo = HexValue(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) return InvalidArgument(where + ": secret must be 64 lowercase hex digits");
    key->secret[i] = static_cast<uint8_t>(hi * 16 + lo);
  }
  key->key_id = id;
  return Status::Ok();
}

std::string FormatKey(const AuthKey& key) {
  static const char* digits = "0123456789abcdef";
  std::string hex;
  for (uint8_t b : key.secret) {
    hex += digits[b >> 4];
    hex += digits[b & 15];
  }
  return std::string(kHeader) + "\nkey_id " + key.key_id + "\nsecret " + hex + "\n";
}

Status LoadKeyFile(const std::string& path, AuthKey* key) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT) {
      return NotFound("key file " + path + " is missing (create it: pathformer_keys ensure " + BaseName(path) + ")");
    }
    return FailedPrecondition("key file " + path + ": " + std::strerror(errno));
  }
  struct stat st {};
  std::string text;
  Status s = Status::Ok();
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    s = FailedPrecondition("key file " + path + " is not a regular file");
  } else if (st.st_uid != ::geteuid()) {
    s = FailedPrecondition("key file " + path + " belongs to uid " + std::to_string(st.st_uid) + ", not to this user");
  } else if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof(mode), "%04o", static_cast<unsigned>(st.st_mode & 07777));
    s = FailedPrecondition("key file " + path + " has mode " + mode +
                           ": readable by group or others; refusing it (chmod 600 " + path + ", then rotate the key)");
  } else if (st.st_size > static_cast<off_t>(kMaxKeyFileBytes)) {
    s = InvalidArgument("key file " + path + " is too large");
  } else {
    text.resize(static_cast<size_t>(st.st_size));
    if (::read(fd, text.data(), text.size()) != static_cast<ssize_t>(text.size())) {
      s = FailedPrecondition("cannot read key file " + path);
    }
  }
  ::close(fd);
  if (!s.ok()) return s;
  AuthKey k;
  if (!(s = ParseKey(text, "key file " + path, &k)).ok()) return s;
  if (k.key_id != BaseName(path)) {
    return InvalidArgument("key file " + path + " holds key id '" + k.key_id + "', not '" + BaseName(path) + "'");
  }
  *key = k;
  return Status::Ok();
}

Status LoadKeys(const std::string& dir, const std::vector<std::string>& key_ids, std::vector<AuthKey>* keys) {
  keys->clear();
  for (const std::string& id : key_ids) {
    if (!ValidKeyId(id)) return InvalidArgument("bad key id '" + id + "'");
    AuthKey k;
    Status s = LoadKeyFile(KeyPath(dir, id), &k);
    if (!s.ok()) return s;
    keys->push_back(k);
  }
  return Status::Ok();
}

Status CreateKey(const std::string& dir, const std::string& key_id) {
  AuthKey k;
  Status s = NewKey(key_id, &k);
  if (!s.ok()) return s;
  struct stat st {};
  if (::lstat(KeyPath(dir, key_id).c_str(), &st) == 0) {
    return FailedPrecondition("key file " + KeyPath(dir, key_id) + " exists (rotate it instead)");
  }
  return WriteKey(dir, k);
}

Status RotateKey(const std::string& dir, const std::string& key_id) {
  AuthKey old;
  Status s = LoadKeyFile(KeyPath(dir, key_id), &old);
  if (!s.ok()) return s;
  AuthKey k;
  if (!(s = NewKey(key_id, &k)).ok()) return s;
  return WriteKey(dir, k);
}

Status EnsureKey(const std::string& dir, const std::string& key_id, bool* created) {
  *created = false;
  struct stat st {};
  if (::lstat(KeyPath(dir, key_id).c_str(), &st) != 0) {
    Status s = CreateKey(dir, key_id);
    *created = s.ok();
    return s;
  }
  AuthKey k;
  return LoadKeyFile(KeyPath(dir, key_id), &k);
}

}  // namespace pathformer
