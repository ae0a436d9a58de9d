// What this binary was built from: the git commit of the source tree at build
// time, whether the tree had uncommitted changes (and a hash of them), the
// compiler and flags, and the versions of the libraries that can change a
// run's numbers or its storage. Read from a header that the build regenerates
// on every build (cmake/build_info.cmake), so a rebuild after a commit or an
// edit reports the new state without re-running cmake.
//
// Thread safety: constant data.
#pragma once

#include <string>

namespace mmrl::base {

struct BuildInfo {
  std::string version;     // the project's version (CMake's PROJECT_VERSION), "0.1.0"
  std::string git_commit;  // 40 hex digits; "" when built outside a git tree
  bool git_dirty = false;  // tracked changes against the commit, or untracked files
  std::string diff_hash;   // first 16 hex digits of a SHA-256 of those changes; "" when clean
  std::string compiler;    // "GNU 12.2.0"
  std::string flags;       // build type, CMAKE_CXX_FLAGS(_<type>) and the project's own flags
  std::string eigen, tbb, protobuf, grpc, sqlite;  // versions found by CMake
};

// This binary's build, read once.
const BuildInfo& GetBuildInfo();

// "0.1.0 (abcdef123456)" or "0.1.0 (abcdef123456-dirty.<diff hash>)", or
// "0.1.0 (unknown commit)": the short form of the code version.
std::string CodeVersion(const BuildInfo& info);

}  // namespace mmrl::base
