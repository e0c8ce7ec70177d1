#include "dlvins/core/atomic_write.h"

#include <fstream>
#include <system_error>

#include <unistd.h>

#include "dlvins/core/error.h"

namespace dlvins {

void writeFileAtomically(const std::filesystem::path& path, std::string_view content) {
  std::error_code ec;
  if (path.has_parent_path()) {
    std::filesystem::create_directories(path.parent_path(), ec);
    if (ec) throw InputError("cannot create output directory: " + ec.message(), {path.parent_path().string(), 0, ""});
  }
  auto tmp = path;
  tmp += ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError("cannot open for writing", {path.string(), 0, ""});
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out) {
      std::filesystem::remove(tmp, ec);
      throw InputError("write failed (disk full?)", {path.string(), 0, ""});
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw InputError("cannot replace file: " + ec.message(), {path.string(), 0, ""});
  }
}

}  // namespace dlvins
