// Key files of authenticated commands: <key dir>/<key_id>.key, one per sender key id.
//
// Format (exactly three lines, ASCII; python_train/pathformer/auth.py reads and writes the same):
//   pathformer-hmac-sha256-v1
//   key_id <key_id>
//   secret <64 lowercase hex digits>
// Invariants enforced on load (any violation: an error naming the file and the fix, so that a
// process refuses to start): the file exists, is a regular file (not a symlink), belongs to the
// effective user, has no group or other permission bits (0600 or stricter), parses, and its
// key_id equals its file name. Written files are created 0600 in a 0700 dir and replaced
// atomically (rename), so a reader sees the old key or the new one, never a mix.
#pragma once

#include <string>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/security/message_auth.h"

namespace pathformer {

// explicit_dir if not empty, else $PATHFORMER_KEYS, else $PATHFORMER_CACHE/keys, else
// $HOME/.cache/pathformer/keys.
std::string KeyDir(const std::string& explicit_dir);
std::string KeyPath(const std::string& dir, const std::string& key_id);

Status ParseKey(const std::string& text, const std::string& where, AuthKey* key);
std::string FormatKey(const AuthKey& key);

Status LoadKeyFile(const std::string& path, AuthKey* key);
Status LoadKeys(const std::string& dir, const std::vector<std::string>& key_ids, std::vector<AuthKey>* keys);

// A new random secret (OpenSSL RAND_bytes). CreateKey refuses an existing file; RotateKey needs
// one (and a sound one); EnsureKey creates a missing key and checks an existing one.
Status CreateKey(const std::string& dir, const std::string& key_id);
Status RotateKey(const std::string& dir, const std::string& key_id);
Status EnsureKey(const std::string& dir, const std::string& key_id, bool* created);

}  // namespace pathformer
