#include "common/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "common/error.h"

namespace fdp::files {

void write_atomically(const std::string& path, std::string_view bytes, std::string_view what) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail("{} {}: cannot create {}: {}", what, path, tmp, std::strerror(errno));
  auto give_up = [&](const char* doing, int err, bool open = true) {
    if (open) ::close(fd);
    ::unlink(tmp.c_str());
    fail("{} {}: {} {} failed: {}; the old file is untouched", what, path, doing, tmp,
         std::strerror(err));
  };
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) give_up("writing", n < 0 ? errno : ENOSPC);
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) give_up("flushing", errno);
  if (::close(fd) != 0) give_up("closing", errno, false);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) give_up("renaming into place", errno, false);
  // The rename is durable only once the directory entry is on disk.
  auto dir = std::filesystem::path(path).parent_path();
  if (dir.empty()) dir = ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace fdp::files
