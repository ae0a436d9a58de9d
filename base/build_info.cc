#include "base/build_info.h"

#include "absl/strings/str_cat.h"
#include "base/build_info_gen.h"  // generated into the build tree (base/CMakeLists.txt)

namespace mmrl::base {

const BuildInfo& GetBuildInfo() {
  static const BuildInfo* const info =
      new BuildInfo{kVersion, kGitCommit, kGitDirty, kDiffHash, kCompiler, kFlags,
                    kEigen,   kTbb,       kProtobuf, kGrpc,     kSqlite};
  return *info;
}

std::string CodeVersion(const BuildInfo& info) {
  if (info.git_commit.empty()) return absl::StrCat(info.version, " (unknown commit)");
  return absl::StrCat(info.version, " (", info.git_commit.substr(0, 12),
                      info.git_dirty ? absl::StrCat("-dirty.", info.diff_hash) : "", ")");
}

}  // namespace mmrl::base
