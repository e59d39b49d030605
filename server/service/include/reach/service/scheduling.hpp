#pragma once
// Thread scheduling on Linux: realtime sessions (a person at the screen) must keep their 0.5 s
// step while fast headless sessions use whatever CPU is left. Fast loops and calibrations run
// at nice 10 (and, for sessions, through a FairGate that bounds how many compute at once);
// realtime loops raise their priority when the process may (root or CAP_SYS_NICE), and stay
// at the default otherwise.
#include <string>

namespace reach::service {

enum class ThreadRole { realtime_loop, background };
// Applies the role to the calling thread. Returns what was applied ("nice 10", "nice -10",
// "default"), for the log; never throws.
std::string apply_thread_role(ThreadRole role);

}  // namespace reach::service
