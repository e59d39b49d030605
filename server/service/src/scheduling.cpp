#include "reach/service/scheduling.hpp"

#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace reach::service {

std::string apply_thread_role(ThreadRole role) {
  const auto tid = static_cast<id_t>(::syscall(SYS_gettid));
  if (role == ThreadRole::background) {
    // Not SCHED_IDLE: a background thread that holds a lock a realtime loop needs (the writer
    // queue, a malloc arena) must still get a core within a tick, so it only yields (nice 10).
    if (::setpriority(PRIO_PROCESS, tid, 10) == 0) return "nice 10";
    return "default";
  }
  // A realtime loop: above the default when allowed (nice is per thread on Linux).
  if (::setpriority(PRIO_PROCESS, tid, -10) == 0) return "nice -10";
  return "default";
}

}  // namespace reach::service
