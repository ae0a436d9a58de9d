// The chart libraries inlined into every report: the UMD builds of Vega,
// Vega-Lite and vega-embed, pinned in package.json / package-lock.json at the
// repository root and embedded into the binary at build time
// (dashboard/embed_assets.cc), so `mmrl report` needs no network and no
// node_modules at run time.
#pragma once

#include <string_view>

namespace mmrl::dashboard {

struct ChartAsset {
  std::string_view name;  // "vega", "vega-lite", "vega-embed"
  std::string_view version;
  std::string_view script;  // minified JavaScript, checked at build time to
                            // hold no "</script" and no "<!--"
};

// In load order: vega, vega-lite, vega-embed.
const ChartAsset* ChartAssets(int* count);

}  // namespace mmrl::dashboard
