#pragma once
// The page's files (services/cell-view/web), compiled into the binary by embed_web.cmake.
#include <optional>
#include <string_view>
#include <utility>

namespace deflash::cell_view {

// The content of web/<name>, e.g. "app.js"; nullopt for any other name.
std::optional<std::string_view> web_asset(std::string_view name);

}  // namespace deflash::cell_view
