// `reach serve`: the service. Configuration from flags > REACH_* environment > --config file >
// defaults (`reach serve --help` lists every key). SIGINT/SIGTERM stop it cleanly: every arm
// stopped, running trials aborted, the database flushed, exit 0.
#include <pthread.h>
#include <unistd.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <csignal>
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "reach/service/config.hpp"
#include "reach/service/log.hpp"
#include "reach/service/service.hpp"

namespace reach::app {

Runner add_serve_command(CLI::App& app) {
  auto* sub = app.add_subcommand("serve", "run the service: REST + WebSocket API, web client, sessions (--help lists the keys)");
  sub->prefix_command();   // every word after `serve` is ours (flags > env > file > defaults)
  sub->set_help_flag();    // --help is ours too: it lists the keys with their defaults
  return [sub] {
    std::vector<std::string> args = sub->remaining();
    bool help = false;
    const service::ServeConfig config = service::load_config(args, service::process_environment(), &help);
    if (help) {
      std::cout << service::usage();
      return 0;
    }
    const bool tty = isatty(STDERR_FILENO);
    const bool json = config.log_format == "json" || (config.log_format == "auto" && !tty);
    service::Logger log(std::cerr, json, service::log_level_from(config.log_level));

    // Signals are taken by sigwait below, so every thread the service starts inherits the mask.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    std::signal(SIGPIPE, SIG_IGN);

#if defined(__GLIBC__)
    // Every session builds a simulated arm whose Bullet collision pools are two blocks of
    // 6.1 and 0.75 MiB, made on an HTTP worker and freed when the session ends. glibc's
    // dynamic mmap threshold rises to the largest block freed, so after the first session
    // those blocks were carved from the workers' arenas, which fragmented and crept up by
    // ~6 MiB steps (the 30-minute soak). A fixed threshold (it also turns off the dynamic
    // one) keeps blocks of 512 KiB and more in their own mappings, returned to the OS when
    // freed; per-step allocations are far smaller, so they stay in the arenas.
    mallopt(M_MMAP_THRESHOLD, 512 * 1024);
#endif
    service::Service svc(config, log);
    svc.start();
    std::cout << "reach: serving on http://" << config.bind << ":" << svc.port() << "\n";
    if (const auto& token = svc.created_admin_token())
      std::cout << "reach: admin token (shown once, also in " << config.var_dir() << "/admin.token): " << *token << "\n";
    std::cout << std::flush;
    int sig = 0;
    sigwait(&signals, &sig);
    log.info("server.signal", {{"signal", sig == SIGINT ? "SIGINT" : "SIGTERM"}});
    svc.shutdown();
    return 0;
  };
}

}  // namespace reach::app
