// The real-UR adapter against a fake controller started here on loopback (127.0.0.1 only): every
// script line it receives is checked, and it answers with real-time state packets.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <regex>
#include <thread>

#include <gtest/gtest.h>

#include "reach/core/errors.hpp"
#include "reach/sim/robot_factory.hpp"
#include "reach/sim/ur_script_arm.hpp"

namespace rs = reach::sim;
using namespace std::chrono_literals;

namespace {

void put_be_double(unsigned char* p, double v) {
  unsigned char b[8];
  std::memcpy(b, &v, 8);
  for (int i = 0; i < 8; ++i) p[i] = b[7 - i];
}

// Listens on 127.0.0.1 (ephemeral port); one client at a time; state packets every 8 ms (125 Hz);
// integrates the last speedl velocity into the reported TCP position.
class FakeUrController {
public:
  FakeUrController() {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    const int one = 1;
    setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_fd_, 4) != 0)
      throw std::runtime_error("fake controller: cannot listen on 127.0.0.1");
    socklen_t len = sizeof a;
    getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { run(); });
  }
  ~FakeUrController() {
    stop_ = true;
    thread_.join();
    ::close(listen_fd_);
  }
  int port() const { return port_; }
  void set_position(const Eigen::Vector3d& p) {
    std::lock_guard<std::mutex> l(mu_);
    pos_ = p;
  }
  void drop_client() { drop_ = true; }
  std::vector<std::string> lines() {
    std::lock_guard<std::mutex> l(mu_);
    return lines_;
  }
  std::vector<std::string> invalid() {
    std::lock_guard<std::mutex> l(mu_);
    return invalid_;
  }
  int connections() const { return connections_; }

private:
  static bool valid(const std::string& s) {
    static const std::string n = R"(-?\d+\.\d{6})";
    static const std::regex speedl("^speedl\\(\\[(" + n + "),(" + n + "),(" + n + "),0\\.000000,0\\.000000,0\\.000000\\]," +
                                   "(\\d+\\.\\d{6}),(\\d+\\.\\d{6})\\)$");
    static const std::regex stopl(R"(^stopl\(\d+\.\d{6}\)$)");
    static const std::regex set_tcp("^set_tcp\\(p\\[0\\.000000,0\\.000000,\\d+\\.\\d{6},0\\.000000,0\\.000000,0\\.000000\\]\\)$");
    std::smatch m;
    if (std::regex_match(s, m, speedl)) {
      const Eigen::Vector3d v(std::stod(m[1]), std::stod(m[2]), std::stod(m[3]));
      const double a = std::stod(m[4]), t = std::stod(m[5]);
      return v.norm() <= 0.25 + 1e-6 && v.z() == 0.0 && a > 0.0 && t > 0.0 && t <= 1.0 + 1e-9;
    }
    return std::regex_match(s, stopl) || std::regex_match(s, set_tcp);
  }
  void handle_line(const std::string& s) {
    std::lock_guard<std::mutex> l(mu_);
    lines_.push_back(s);
    if (!valid(s)) invalid_.push_back(s);
    std::smatch m;
    static const std::regex speedl(R"(^speedl\(\[([-\d.]+),([-\d.]+),)");
    if (std::regex_search(s, m, speedl)) vel_ = Eigen::Vector3d(std::stod(m[1]), std::stod(m[2]), 0.0);
    if (s.rfind("stopl", 0) == 0) vel_.setZero();
  }
  void send_packet(int fd, double t) {
    unsigned char p[1108] = {};
    const std::uint32_t len = htonl(1108);
    std::memcpy(p, &len, 4);
    put_be_double(p + 4, t);
    std::lock_guard<std::mutex> l(mu_);
    for (int i = 0; i < 6; ++i) put_be_double(p + 252 + 8 * i, 0.1 * i);  // q actual
    const double tool[6] = {pos_.x(), pos_.y(), pos_.z(), std::numbers::pi, 0.0, 0.0};  // tool z down
    for (int i = 0; i < 6; ++i) put_be_double(p + 444 + 8 * i, tool[i]);
    for (int i = 0; i < 3; ++i) put_be_double(p + 492 + 8 * i, vel_[i]);
    ::send(fd, p, sizeof p, MSG_NOSIGNAL);
  }
  void run() {
    while (!stop_) {
      pollfd lp{listen_fd_, POLLIN, 0};
      if (::poll(&lp, 1, 5) != 1) continue;
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd < 0) continue;
      ++connections_;
      drop_ = false;
      std::string pending;
      auto last = std::chrono::steady_clock::now();
      double t = 0;
      while (!stop_ && !drop_) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, 2) == 1) {
          char buf[1024];
          const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
          if (n <= 0) break;
          pending.append(buf, static_cast<std::size_t>(n));
          for (std::size_t nl; (nl = pending.find('\n')) != std::string::npos; pending.erase(0, nl + 1))
            handle_line(pending.substr(0, nl));
        }
        const auto now = std::chrono::steady_clock::now();
        if (now - last >= 8ms) {
          const double dt = std::chrono::duration<double>(now - last).count();
          last = now;
          t += dt;
          {
            std::lock_guard<std::mutex> l(mu_);
            pos_ += vel_ * dt;
          }
          send_packet(fd, t);
        }
      }
      ::close(fd);
    }
  }

  int listen_fd_ = -1, port_ = 0;
  std::thread thread_;
  std::atomic<bool> stop_{false}, drop_{false};
  std::atomic<int> connections_{0};
  std::mutex mu_;
  std::vector<std::string> lines_, invalid_;
  Eigen::Vector3d pos_{-0.475, 0.0, 0.0}, vel_{0.0, 0.0, 0.0};
};

rs::UrScriptArmConfig loopback(int port) {
  rs::UrScriptArmConfig c;
  c.host = "127.0.0.1";
  c.port = port;
  return c;
}

template <class F> bool wait_until(rs::UrScriptArm& arm, F pred) {
  const auto end = std::chrono::steady_clock::now() + 3s;
  while (std::chrono::steady_clock::now() < end) {
    arm.step(0.0);
    if (pred()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return false;
}

bool has_line(FakeUrController& fake, const std::string& s) {
  for (const auto& l : fake.lines())
    if (l == s) return true;
  return false;
}

}  // namespace

TEST(SimUrScriptArm, SendsCheckedScriptLinesAndReadsTheStatePackets) {
  FakeUrController fake;
  rs::UrScriptArm arm(loopback(fake.port()));
  ASSERT_TRUE(wait_until(arm, [&] { return arm.packets_received() > 0; }));
  EXPECT_TRUE(has_line(fake, "set_tcp(p[0.000000,0.000000,0.150000,0.000000,0.000000,0.000000])"));
  const rs::ArmState s0 = arm.state();
  EXPECT_NEAR(s0.tcp_pose.translation().x(), -0.475, 1e-3);
  EXPECT_NEAR(s0.q_rad[5], 0.5, 1e-12);
  EXPECT_LT(s0.tilt_rad, 1e-9);
  EXPECT_FALSE(s0.flags.disconnected);
  arm.speedl({0.027, 0.0, 0.0}, 0.25, 0.5);
  ASSERT_TRUE(wait_until(arm, [&] {
    return has_line(fake, "speedl([0.027000,0.000000,0.000000,0.000000,0.000000,0.000000],0.250000,0.500000)");
  }));
  ASSERT_TRUE(wait_until(arm, [&] { return arm.state().tcp_pose.translation().x() > -0.475 + 5e-4; }));
  EXPECT_NEAR(arm.state().tcp_velocity_mps.x(), 0.027, 1e-9);
  arm.stopl(2.0);
  ASSERT_TRUE(wait_until(arm, [&] { return has_line(fake, "stopl(2.000000)"); }));
  EXPECT_TRUE(fake.invalid().empty()) << fake.invalid().front();
}

TEST(SimUrScriptArm, Watchdog_SendsStoplWhenCommandsStop) {
  FakeUrController fake;
  rs::UrScriptArm arm(loopback(fake.port()));
  arm.speedl({0.0, 0.02, 0.0}, 0.25, 0.0);  // no duration: the robot is told t = watchdog (1 s)
  ASSERT_TRUE(wait_until(arm, [&] {
    return has_line(fake, "speedl([0.000000,0.020000,0.000000,0.000000,0.000000,0.000000],0.250000,1.000000)");
  }));
  arm.step(0.99);
  EXPECT_FALSE(arm.state().flags.watchdog_tripped);
  arm.step(0.02);
  EXPECT_TRUE(arm.state().flags.watchdog_tripped);
  EXPECT_FALSE(arm.state().flags.moving);
  ASSERT_TRUE(wait_until(arm, [&] { return has_line(fake, "stopl(10.000000)"); }));
  EXPECT_TRUE(fake.invalid().empty());
}

TEST(SimUrScriptArm, CommandOutOfTheBoard_IsClampedAtTheEdgeAndReported) {
  FakeUrController fake;
  fake.set_position({-0.240, 0.1, 0.0});  // on the near edge (x_max)
  rs::UrScriptArm arm(loopback(fake.port()));
  ASSERT_TRUE(wait_until(arm, [&] { return arm.packets_received() > 0; }));
  arm.speedl({0.02, 0.01, 0.0}, 0.25, 0.5);
  EXPECT_TRUE(arm.state().flags.at_boundary);
  EXPECT_EQ(arm.state().boundary_clamps, 1u);
  ASSERT_TRUE(wait_until(arm, [&] {
    return has_line(fake, "speedl([0.000000,0.010000,0.000000,0.000000,0.000000,0.000000],0.250000,0.500000)");
  }));
  EXPECT_TRUE(fake.invalid().empty());
}

TEST(SimUrScriptArm, LostConnection_IsReportedAndReconnected) {
  FakeUrController fake;
  rs::UrScriptArm arm(loopback(fake.port()));
  ASSERT_TRUE(wait_until(arm, [&] { return arm.packets_received() > 0; }));
  fake.drop_client();
  ASSERT_TRUE(wait_until(arm, [&] { return arm.state().flags.disconnected; }));
  arm.step(1.0);  // the reconnect interval
  EXPECT_FALSE(arm.state().flags.disconnected);
  ASSERT_TRUE(wait_until(arm, [&] { return fake.connections() == 2; }));
  const std::uint64_t before = arm.packets_received();
  ASSERT_TRUE(wait_until(arm, [&] { return arm.packets_received() > before; }));
  EXPECT_TRUE(fake.invalid().empty());
}

// The connection drops while the arm moves. The robot stops on its own (every
// speedl carries t <= the watchdog, after which the controller decelerates), the adapter
// reports the arm stopped and disconnected at once, and after the reconnect nothing resumes:
// no command is re-sent until the caller sends a new one.
TEST(SimUrScriptArm, LostConnectionWhileMoving_RobotStopsOnItsOwnAndNothingResumes) {
  FakeUrController fake;
  rs::UrScriptArm arm(loopback(fake.port()));
  ASSERT_TRUE(wait_until(arm, [&] { return arm.packets_received() > 0; }));
  arm.speedl({0.02, 0.0, 0.0}, 0.25, 0.5);
  ASSERT_TRUE(wait_until(arm, [&] {
    return has_line(fake, "speedl([0.020000,0.000000,0.000000,0.000000,0.000000,0.000000],0.250000,0.500000)");
  }));
  EXPECT_TRUE(arm.state().flags.moving);
  const auto count_speedl = [&] {
    int n = 0;
    for (const auto& l : fake.lines()) n += l.rfind("speedl(", 0) == 0;
    return n;
  };
  const int speedl_before = count_speedl();
  fake.drop_client();
  ASSERT_TRUE(wait_until(arm, [&] { return arm.state().flags.disconnected; }));
  EXPECT_FALSE(arm.state().flags.moving);
  EXPECT_EQ(arm.state().reference_velocity_mps.norm(), 0.0);
  arm.step(1.0);  // the reconnect interval
  ASSERT_TRUE(wait_until(arm, [&] { return fake.connections() == 2 && !arm.state().flags.disconnected; }));
  for (int i = 0; i < 20; ++i) arm.step(0.05);  // a second of the caller's clock, connected again
  EXPECT_EQ(count_speedl(), speedl_before) << "a command was re-sent after the reconnect";
  EXPECT_FALSE(arm.state().flags.moving);
  EXPECT_TRUE(fake.invalid().empty());
}

TEST(SimUrScriptArm, NoController_IsAClearErrorAndABadAddressIsRejected) {
  int port = 0;
  {
    const int s = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
    ::close(s);  // nothing listens there now
  }
  try {
    rs::UrScriptArm arm(loopback(port));
    FAIL();
  } catch (const reach::Error& e) {
    EXPECT_EQ(e.code(), "robot.unreachable");
  }
  rs::UrScriptArmConfig c = loopback(port);
  c.host = "robot.local";
  try {
    rs::UrScriptArm arm(c);
    FAIL();
  } catch (const reach::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("host"), std::string::npos);
  }
}

TEST(SimRobotFactory, ConfigurationSelectsTheSimulatedArmByDefaultOrTheRealOne) {
  rs::RobotConfig c;
  const std::unique_ptr<rs::RobotArm> sim = rs::make_robot_arm(c);
  ASSERT_NE(dynamic_cast<rs::SimArm*>(sim.get()), nullptr);
  FakeUrController fake;
  c.kind = "ur";
  c.ur = loopback(fake.port());
  const std::unique_ptr<rs::RobotArm> ur = rs::make_robot_arm(c);
  EXPECT_NE(dynamic_cast<rs::UrScriptArm*>(ur.get()), nullptr);
  c.kind = "kuka";
  try {
    rs::make_robot_arm(c);
    FAIL();
  } catch (const reach::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("robot.kind"), std::string::npos);
  }
}
