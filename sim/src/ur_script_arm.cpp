// The real-UR adapter: URScript over the real-time interface, state packets back.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "reach/core/errors.hpp"
#include "reach/sim/ur_script_arm.hpp"

namespace reach::sim {
namespace {

// Real-time interface packet (CB3 3.x): int32 length, then big-endian doubles. Byte offsets
// from the packet start of the fields read here.
constexpr std::size_t kOffQActual = 252, kOffQdActual = 300, kOffToolVectorActual = 444,
                      kOffTcpSpeedActual = 492, kMinPacket = 540, kMaxPacket = 1 << 16;

double be_double(const unsigned char* p) {
  unsigned char b[8];
  for (int i = 0; i < 8; ++i) b[i] = p[7 - i];
  double d;
  std::memcpy(&d, b, 8);
  return d;
}
std::uint32_t be_u32(const unsigned char* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | std::uint32_t(p[3]);
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", v == 0.0 ? 0.0 : v);
  return buf;
}

}  // namespace

void UrScriptArmConfig::validate() const {
  in_addr addr{};
  require(inet_pton(AF_INET, host.c_str(), &addr) == 1, "host", "'" + host + "'", "an IPv4 address, e.g. 192.168.1.10");
  require_within("port", port, 1, 65535);
  require_within("connect_timeout_s", connect_timeout_s, 1e-3, 60.0);
  require_within("reconnect_interval_s", reconnect_interval_s, 1e-3, 3600.0);
  require(watchdog_s > 0.0 && watchdog_s <= 10.0, "watchdog_s", detail::to_text(watchdog_s), "(0, 10]");
  require_within("stop_accel_mps2", stop_accel_mps2, kMinToolAccel_mps2, kMaxToolAccel_mps2);
  require(max_tool_speed_mps > 0.0 && max_tool_speed_mps <= kMaxToolSpeedLimit_mps, "max_tool_speed_mps",
          detail::to_text(max_tool_speed_mps), "(0, " + detail::to_text(kMaxToolSpeedLimit_mps) + "]");
  require_within("pen_length_m", pen_length_m, 0.0, 0.5);
  board.validate();
  require_within("board_margin_m", board_margin_m, 0.0, 0.1);
}

struct UrScriptArm::Impl {
  UrScriptArmConfig cfg;
  int fd = -1;
  std::vector<unsigned char> buffer;
  std::uint64_t packets = 0;
  double t_s = 0.0;
  double last_command_s = 0.0;
  double next_reconnect_s = 0.0;
  Eigen::Vector3d v_cmd = Eigen::Vector3d::Zero();  // what the robot was last told
  Eigen::Vector3d v_asked = Eigen::Vector3d::Zero();  // what the caller asked (after the cap)
  double accel = kDefaultToolAccel_mps2;
  double duration = 0.0;
  std::uint64_t clamps = 0;
  ArmState st;
  SnapshotSink sink;
  double snapshot_period_s = 1.0 / kDefaultSnapshotRate_hz;
  double next_snapshot_s = 0.0;

  explicit Impl(UrScriptArmConfig c) : cfg(std::move(c)) {}
  ~Impl() { close_socket(); }

  void close_socket() {
    if (fd >= 0) ::close(fd);
    fd = -1;
    buffer.clear();
  }

  bool connect_once() {
    close_socket();
    const int s = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (s < 0) return false;
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(cfg.port));
    inet_pton(AF_INET, cfg.host.c_str(), &a.sin_addr);
    int rc = ::connect(s, reinterpret_cast<const sockaddr*>(&a), sizeof a);
    if (rc != 0 && errno == EINPROGRESS) {
      pollfd p{s, POLLOUT, 0};
      rc = ::poll(&p, 1, static_cast<int>(cfg.connect_timeout_s * 1000));
      int err = 0;
      socklen_t len = sizeof err;
      rc = (rc == 1 && getsockopt(s, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err == 0) ? 0 : -1;
    }
    if (rc != 0) {
      ::close(s);
      return false;
    }
    const int one = 1;
    setsockopt(s, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    fd = s;
    st.flags.disconnected = false;
    // The pen is the robot's TCP, so speedl moves the pen tip and the pose reported is the tip's.
    return send_line("set_tcp(p[0.000000,0.000000," + num(cfg.pen_length_m) + ",0.000000,0.000000,0.000000])");
  }

  void drop_connection() {
    close_socket();
    st.flags.disconnected = true;
    st.flags.moving = false;  // the robot's program ends with the connection; its speedl times out
    v_cmd.setZero();
    v_asked.setZero();
    next_reconnect_s = t_s + cfg.reconnect_interval_s;
  }

  bool send_line(const std::string& line) {
    if (fd < 0) return false;
    const std::string msg = line + "\n";
    std::size_t sent = 0;
    while (sent < msg.size()) {
      const ssize_t n = ::send(fd, msg.data() + sent, msg.size() - sent, MSG_NOSIGNAL);
      if (n > 0) {
        sent += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        pollfd p{fd, POLLOUT, 0};
        if (::poll(&p, 1, 100) == 1) continue;
      }
      drop_connection();
      return false;
    }
    return true;
  }

  void send_speedl(const Eigen::Vector3d& v) {
    // The time given to the robot is bounded by the watchdog: if this program dies, the robot
    // stops by itself when that time runs out.
    const double t = duration > 0.0 ? std::min(duration, cfg.watchdog_s) : cfg.watchdog_s;
    send_line("speedl([" + num(v.x()) + "," + num(v.y()) + "," + num(v.z()) + ",0.000000,0.000000,0.000000]," +
              num(accel) + "," + num(t) + ")");
    v_cmd = v;
  }

  // The velocity with the components that would leave the board (plus margin) removed.
  Eigen::Vector3d inside_board(const Eigen::Vector3d& v, bool& clamped) const {
    const Eigen::Vector3d p = st.tcp_pose.translation();
    const double lo[2] = {cfg.board.x_min_m - cfg.board_margin_m, cfg.board.y_min_m - cfg.board_margin_m};
    const double hi[2] = {cfg.board.x_max_m + cfg.board_margin_m, cfg.board.y_max_m + cfg.board_margin_m};
    Eigen::Vector3d out = v;
    clamped = false;
    if (packets == 0) return out;
    for (int a = 0; a < 2; ++a)
      if ((p[a] >= hi[a] && out[a] > 0.0) || (p[a] <= lo[a] && out[a] < 0.0)) {
        out[a] = 0.0;
        clamped = true;
      }
    return out;
  }

  void apply_board() {
    bool clamped = false;
    const Eigen::Vector3d v = inside_board(v_asked, clamped);
    if (clamped && !st.flags.at_boundary) ++clamps;
    st.flags.at_boundary = clamped;
    if ((v - v_cmd).norm() > 1e-12) send_speedl(v);
  }

  void read_packets() {
    if (fd < 0) return;
    unsigned char tmp[4096];
    for (;;) {
      const ssize_t n = ::recv(fd, tmp, sizeof tmp, 0);
      if (n > 0) {
        buffer.insert(buffer.end(), tmp, tmp + n);
        continue;
      }
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
      if (n < 0 && errno == EINTR) continue;
      drop_connection();  // closed by the robot, or an error
      return;
    }
    std::size_t pos = 0;
    while (buffer.size() - pos >= 4) {
      const std::uint32_t len = be_u32(&buffer[pos]);
      if (len < 4 || len > kMaxPacket) {
        drop_connection();  // not the real-time stream
        return;
      }
      if (buffer.size() - pos < len) break;
      if (len >= kMinPacket) parse(&buffer[pos]);
      pos += len;
    }
    buffer.erase(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(pos));
  }

  void parse(const unsigned char* p) {
    for (int i = 0; i < kNumJoints; ++i) {
      st.q_rad[i] = be_double(p + kOffQActual + 8 * static_cast<std::size_t>(i));
      st.qd_radps[i] = be_double(p + kOffQdActual + 8 * static_cast<std::size_t>(i));
    }
    double tv[6], ts[6];
    for (int i = 0; i < 6; ++i) {
      tv[i] = be_double(p + kOffToolVectorActual + 8 * static_cast<std::size_t>(i));
      ts[i] = be_double(p + kOffTcpSpeedActual + 8 * static_cast<std::size_t>(i));
    }
    const Eigen::Vector3d rv(tv[3], tv[4], tv[5]);
    st.tcp_pose = Eigen::Isometry3d::Identity();
    st.tcp_pose.translation() = Eigen::Vector3d(tv[0], tv[1], tv[2]);
    if (rv.norm() > 0.0) st.tcp_pose.linear() = Eigen::AngleAxisd(rv.norm(), rv.normalized()).toRotationMatrix();
    st.tcp_velocity_mps = Eigen::Vector3d(ts[0], ts[1], ts[2]);
    st.tilt_rad = std::acos(std::clamp(-st.tcp_pose.linear()(2, 2), -1.0, 1.0));
    ++packets;
  }
};

UrScriptArm::UrScriptArm(UrScriptArmConfig config) {
  config.validate();
  impl_ = std::make_unique<Impl>(std::move(config));
  if (!impl_->connect_once())
    throw Error("robot.unreachable", "cannot connect to the robot at " + impl_->cfg.host + ":" +
                                         std::to_string(impl_->cfg.port));
}

UrScriptArm::~UrScriptArm() {
  if (impl_ && impl_->fd >= 0) impl_->send_line("stopl(" + num(impl_->cfg.stop_accel_mps2) + ")");
}

void UrScriptArm::speedl(const Eigen::Vector3d& v_base_mps, double accel_mps2, double duration_s) {
  check_speedl_arguments(v_base_mps, accel_mps2, duration_s);
  Impl& m = *impl_;
  Eigen::Vector3d v(v_base_mps.x(), v_base_mps.y(), 0.0);
  const double n = v.norm();
  m.st.flags.speed_capped = n > m.cfg.max_tool_speed_mps;
  if (m.st.flags.speed_capped) v *= m.cfg.max_tool_speed_mps / n;
  m.v_asked = v;
  m.accel = accel_mps2;
  m.duration = duration_s;
  m.last_command_s = m.t_s;
  m.st.flags.watchdog_tripped = false;
  m.st.flags.moving = v.squaredNorm() > 0.0;
  bool clamped = false;
  const Eigen::Vector3d inside = m.inside_board(v, clamped);
  if (clamped && !m.st.flags.at_boundary) ++m.clamps;
  m.st.flags.at_boundary = clamped;
  m.send_speedl(inside);
}

void UrScriptArm::stopl(double accel_mps2) {
  require_within("accel_mps2", accel_mps2, kMinToolAccel_mps2, kMaxToolAccel_mps2);
  Impl& m = *impl_;
  m.v_asked.setZero();
  m.v_cmd.setZero();
  m.last_command_s = m.t_s;
  m.st.flags.moving = false;
  m.send_line("stopl(" + num(accel_mps2) + ")");
}

void UrScriptArm::step(double dt_s) {
  require_within("dt_s", dt_s, 0.0, kMaxDuration_s);
  Impl& m = *impl_;
  m.t_s += dt_s;
  if (m.fd < 0) {
    if (m.t_s + 1e-12 >= m.next_reconnect_s && !m.connect_once()) m.next_reconnect_s = m.t_s + m.cfg.reconnect_interval_s;
  } else {
    m.read_packets();
  }
  if (m.fd >= 0 && m.st.flags.moving) {
    if (m.duration > 0.0 && m.t_s >= m.last_command_s + m.duration) {
      m.st.flags.moving = false;  // the robot's own speedl time has run out
      m.v_asked.setZero();
      m.v_cmd.setZero();
    } else if (m.t_s >= m.last_command_s + m.cfg.watchdog_s) {
      m.send_line("stopl(" + num(m.cfg.stop_accel_mps2) + ")");
      m.st.flags.watchdog_tripped = true;
      m.st.flags.moving = false;
      m.v_asked.setZero();
      m.v_cmd.setZero();
    } else {
      m.apply_board();
    }
  }
  if (m.sink && m.t_s + 1e-12 >= m.next_snapshot_s) {
    m.sink(state());
    while (m.next_snapshot_s <= m.t_s + 1e-12) m.next_snapshot_s += m.snapshot_period_s;
  }
}

double UrScriptArm::time_s() const { return impl_->t_s; }

ArmState UrScriptArm::state() const {
  ArmState s = impl_->st;
  s.t_s = impl_->t_s;
  s.reference_velocity_mps = impl_->v_cmd;
  s.boundary_clamps = impl_->clamps;
  return s;
}

void UrScriptArm::set_snapshot_sink(SnapshotSink sink, double rate_hz) {
  require_within("rate_hz", rate_hz, 1e-3, 1000.0);
  impl_->sink = std::move(sink);
  impl_->snapshot_period_s = 1.0 / rate_hz;
  impl_->next_snapshot_s = impl_->t_s + impl_->snapshot_period_s;
}

std::uint64_t UrScriptArm::packets_received() const { return impl_->packets; }

}  // namespace reach::sim
