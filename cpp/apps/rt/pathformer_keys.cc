// pathformer_keys: create, rotate and list the keys of authenticated commands (docs/security.md).
//
//   pathformer_keys [--dir DIR] [--channels FILE] ensure [ID...]   create the missing keys (default:
//                                                                  every key id config/lcm_channels.yaml names)
//   pathformer_keys [--dir DIR] create ID...                        new keys (refuses existing files)
//   pathformer_keys [--dir DIR] rotate ID...                        new secrets for existing key ids
//   pathformer_keys [--dir DIR] show                                key ids, modes, state (never secrets)
// Key dir: --dir, else config auth.key_dir, else $PATHFORMER_KEYS, $PATHFORMER_CACHE/keys,
// ~/.cache/pathformer/keys. Receivers load keys at start: restart them after a rotation.
// Exit status: 0 ok, 1 a key operation failed (the reason is printed), 2 usage.
#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <vector>

#include "pathformer/security/key_file.h"
#include "rt_config.h"

namespace {
int Usage(const std::string& why) {
  std::fprintf(stderr,
               "pathformer_keys: %s\nusage: pathformer_keys [--dir DIR] [--channels FILE] "
               "ensure [ID...] | create ID... | rotate ID... | show\n",
               why.c_str());
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace pathformer;
  std::string dir, channels_path = rt::DefaultConfigPath("lcm_channels.yaml");
  if (const char* e = std::getenv("PATHFORMER_LCM_CONFIG")) channels_path = e;
  std::vector<std::string> args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--dir" || a == "--channels") && i + 1 >= argc) return Usage(a + " needs a value");
    if (a == "--dir") dir = argv[++i];
    else if (a == "--channels") channels_path = argv[++i];
    else if (a == "-h" || a == "--help") return Usage("help"), 0;
    else args.push_back(a);
  }
  if (args.empty()) return Usage("no command");
  rt::ChannelsConfig ch;
  Status s = rt::LoadChannelsConfig(channels_path, &ch);
  if (!s.ok()) return Usage(s.ToString());
  dir = KeyDir(dir.empty() ? ch.key_dir : dir);
  const std::string cmd = args[0];
  std::vector<std::string> ids(args.begin() + 1, args.end());
  if (cmd == "show") {
    std::vector<std::string> names;
    if (DIR* d = ::opendir(dir.c_str())) {
      while (dirent* e = ::readdir(d)) {
        const std::string n = e->d_name;
        if (n.size() > 4 && n[0] != '.' && n.compare(n.size() - 4, 4, ".key") == 0) names.push_back(n.substr(0, n.size() - 4));
      }
      ::closedir(d);
    }
    std::sort(names.begin(), names.end());
    for (const std::string& id : names) {
      struct stat st {};
      ::lstat(KeyPath(dir, id).c_str(), &st);
      AuthKey k;
      const Status ks = LoadKeyFile(KeyPath(dir, id), &k);
      std::printf("%s\t%04o\t%s\t%s\n", id.c_str(), static_cast<unsigned>(st.st_mode & 07777), KeyPath(dir, id).c_str(),
                  ks.ok() ? "ok" : ("REFUSED: " + ks.message()).c_str());
    }
    return 0;
  }
  if (cmd == "ensure" && ids.empty()) {
    std::set<std::string> all(ch.command_senders.begin(), ch.command_senders.end());
    all.insert(ch.servo_senders.begin(), ch.servo_senders.end());
    all.insert(ch.daemon_key);
    ids.assign(all.begin(), all.end());
  }
  if (ids.empty()) return Usage(cmd + " needs key ids");
  int rc = 0;
  for (const std::string& id : ids) {
    bool created = false;
    if (cmd == "ensure") s = EnsureKey(dir, id, &created);
    else if (cmd == "create") s = CreateKey(dir, id), created = s.ok();
    else if (cmd == "rotate") s = RotateKey(dir, id);
    else return Usage("unknown command " + cmd);
    if (!s.ok()) {
      std::fprintf(stderr, "pathformer_keys: %s\n", s.message().c_str());
      rc = 1;
      continue;
    }
    std::printf("%s\t%s\t%s\n", id.c_str(), cmd == "rotate" ? "rotated" : created ? "created" : "ok",
                KeyPath(dir, id).c_str());
  }
  return rc;
}
