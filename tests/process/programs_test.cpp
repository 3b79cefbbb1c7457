// Each program checked by an independent reader: a small grammar for the statements the writer uses
// (regular expressions per statement, numbers parsed back), the poses re-computed from the program text
// (RAPID quaternions, KUKA A/B/C as Rz Ry Rx, UR rotation vectors in metres) and compared with the plan's,
// with speeds and forces in the controller's units.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <regex>
#include <sstream>
#include <string>

#include "deflash/core/error.hpp"
#include "deflash/process/programs.hpp"

namespace deflash::process {
namespace {

constexpr double kPi = 3.14159265358979323846;

// An arc of 240 mm radius over 90 degrees in a tilted plane, the tool into the arc's centre, with lead and
// tilt: orientations that change along the path in all three angles.
robot::ToolPath arc_path() {
  robot::ToolPath path;
  const double r = 240, h = 2;
  const std::size_t n = std::size_t(std::round(r * kPi / 2 / h)) + 1;
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  for (std::size_t i = 0; i < n; ++i) {
    const double t = double(i) * h / r;
    Eigen::Matrix3d R;
    R.col(0) = tilt * Eigen::Vector3d(-std::sin(t), std::cos(t), 0);
    R.col(2) = tilt * Eigen::Vector3d(-std::cos(t), -std::sin(t), 0);
    R.col(1) = R.col(2).cross(R.col(0));
    robot::Pose pose;
    pose.position_mm = tilt * (r * Eigen::Vector3d(std::cos(t), std::sin(t), 0)) + Eigen::Vector3d(10, 20, 30);
    pose.orientation = Eigen::Quaterniond(R);
    path.waypoints_scan.push_back(pose);
  }
  path.spacing_mm = h;
  return path;
}

struct Fixture {
  ProcessPlan plan;
  std::vector<Move> moves;  // in the program frame
  ProgramInfo info;
  Fixture() {
    FlashProfile profile;
    for (int s = 0; s <= 377; ++s) {
      profile.s_mm.push_back(s);
      profile.height_mm.push_back((s >= 40 && s <= 120) ? 0.8 : (s >= 250 && s <= 300) ? 0.3 : 0);
    }
    ProcessOptions o;
    o.lead_deg = 8;
    o.tilt_deg = -12;
    plan = plan_process(arc_path(), profile, o);
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(2.5, Eigen::Vector3d(0.2, -0.5, 1).normalized()).toRotationMatrix();
    T.topRightCorner<3, 1>() = Eigen::Vector3d(800, -150, 420);
    moves = moves_in_frame(plan.moves, T);
    info.job_id = "job-42";
    info.part = "P-100";
    info.calibration_id = "cell 3";
    info.robot_model = "test";
    info.T_flange_to_tcp(2, 3) = 180;
  }
};

struct Statement {
  std::string kind;   // what the reader recognised
  Eigen::Vector3d p_mm;
  Eigen::Matrix3d R;
  double speed_mm_s = 0, force_n = 0;
};

struct Expected {
  std::string kind;
  const robot::Pose* pose;
  double speed_mm_s, force_n;
};

// The statement sequence each program must have for the plan (the writer's documented mapping).
std::vector<Expected> expected(const std::vector<Move>& moves, const std::string& lang) {
  std::vector<Expected> out;
  bool first = true;
  for (std::size_t k = 0; k < moves.size(); ++k) {
    const Move& m = moves[k];
    switch (m.kind) {
      case MoveKind::traverse:
        for (std::size_t i = 1; i < m.poses.size(); ++i) out.push_back({"air", &m.poses[i], m.speed_mm_s, 0});
        break;
      case MoveKind::approach:
        if (first) out.push_back({"joint", &m.poses.front(), lang == "rapid" ? m.speed_mm_s : -1, 0});
        first = false;
        if (lang != "rapid") out.push_back({"air", &m.poses.back(), m.speed_mm_s, 0});
        break;
      case MoveKind::contact:
        if (lang == "rapid") out.push_back({"press_start", &m.poses.front(), moves[k - 1].speed_mm_s, m.force_n});
        for (std::size_t i = 1; i < m.poses.size(); ++i)
          out.push_back({"press", &m.poses[i], m.speed_mm_s, lang == "krl" ? -1 : m.force_n});
        break;
      case MoveKind::retract:
        out.push_back({lang == "rapid" ? "press_end" : "air", &m.poses.back(), m.speed_mm_s, 0});
        break;
    }
  }
  return out;
}

void compare(const std::vector<Statement>& got, const std::vector<Expected>& want, double position_tolerance_mm,
             double angle_tolerance_rad) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].kind, want[i].kind) << i;
    EXPECT_LT((got[i].p_mm - want[i].pose->position_mm).norm(), position_tolerance_mm) << i;
    const double angle = Eigen::AngleAxisd(got[i].R.transpose() * want[i].pose->orientation.toRotationMatrix()).angle();
    EXPECT_LT(angle, angle_tolerance_rad) << i;
    if (want[i].speed_mm_s >= 0) {
      EXPECT_NEAR(got[i].speed_mm_s, want[i].speed_mm_s, 1e-3) << i << " " << got[i].kind;
    }
    if (want[i].force_n >= 0) {
      EXPECT_NEAR(got[i].force_n, want[i].force_n, 0.05) << i << " " << got[i].kind;
    }
  }
}

const std::string kNum = R"(([-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?))";

std::vector<Statement> read_rapid(const std::string& text) {
  std::map<std::string, double> speeds;
  const std::regex speed_decl(R"(CONST speeddata (\w+):=\[)" + kNum + ",");
  for (std::sregex_iterator it(text.begin(), text.end(), speed_decl), end; it != end; ++it)
    speeds[(*it)[1]] = std::stod((*it)[2]);
  const std::string target = R"(\[\[)" + kNum + "," + kNum + "," + kNum + R"(\],\[)" + kNum + "," + kNum + "," + kNum +
                             "," + kNum + R"(\],\[0,0,0,0\],\[9E\+09,9E\+09,9E\+09,9E\+09,9E\+09,9E\+09\]\])";
  const std::regex stmt(R"(^\s*(MoveJ|MoveL|FCPress1LStart|FCPressL|FCPressEnd) )" + target +
                        R"(,(\w+)(?:\\Fz:=)?(?:)" + kNum + R"()?(?:,)" + kNum + R"()?,(?:(\w+),)? tDeflash\\WObj:=wobjDeflash;$)");
  std::vector<Statement> out;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    std::smatch m;
    const std::size_t start = line.find_first_not_of(' ');
    if (start == std::string::npos || line[start] == '!') continue;  // comments
    if (line.find("Move") == std::string::npos && line.find("FCPress") == std::string::npos) continue;
    if (!std::regex_match(line, m, stmt)) {
      ADD_FAILURE() << "not a statement of the grammar: " << line;
      continue;
    }
    Statement s;
    const std::string op = m[1];
    s.kind = op == "MoveJ" ? "joint" : op == "MoveL" ? "air" : op == "FCPress1LStart" ? "press_start" : op == "FCPressL" ? "press" : "press_end";
    s.p_mm = Eigen::Vector3d(std::stod(m[2]), std::stod(m[3]), std::stod(m[4]));
    const Eigen::Quaterniond q(std::stod(m[5]), std::stod(m[6]), std::stod(m[7]), std::stod(m[8]));
    EXPECT_NEAR(q.norm(), 1, 2e-6) << line;
    EXPECT_GE(q.w(), 0) << line;
    s.R = q.normalized().toRotationMatrix();
    EXPECT_TRUE(speeds.count(m[9])) << "undeclared speed " << m[9];
    s.speed_mm_s = speeds[m[9]];
    if (op == "FCPress1LStart") {
      s.force_n = std::stod(m[10]);
      EXPECT_NEAR(std::stod(m[11]), s.force_n / 2, 0.06) << line;  // the force threshold
    } else if (op == "FCPressL") {
      s.force_n = std::stod(m[10].matched ? m[10].str() : m[11].str());
    }
    out.push_back(s);
  }
  return out;
}

std::vector<Statement> read_krl(const std::string& src) {
  const std::string frame = R"(\{X )" + kNum + ",Y " + kNum + ",Z " + kNum + ",A " + kNum + ",B " + kNum + ",C " + kNum + R"(\})";
  const std::regex move(R"(^(LIN|PTP) )" + frame + R"(( C_DIS)?$)");
  const std::regex vel(R"(^\$VEL\.CP = )" + kNum + "$");
  std::vector<Statement> out;
  double speed_m_s = -1;
  bool contact = false;
  std::istringstream lines(src);
  std::string line;
  while (std::getline(lines, line)) {
    std::smatch m;
    if (std::regex_match(line, m, vel)) {
      speed_m_s = std::stod(m[1]);
      continue;
    }
    if (line.rfind("; span ", 0) == 0) contact = true;
    if (line.rfind("; retract", 0) == 0 || line.rfind("; traverse", 0) == 0 || line.rfind("; approach", 0) == 0)
      contact = false;
    if (line.rfind("LIN", 0) != 0 && line.rfind("PTP", 0) != 0) continue;
    if (!std::regex_match(line, m, move)) {
      ADD_FAILURE() << "not a statement of the grammar: " << line;
      continue;
    }
    Statement s;
    s.kind = m[1] == "PTP" ? "joint" : contact ? "press" : "air";
    s.p_mm = Eigen::Vector3d(std::stod(m[2]), std::stod(m[3]), std::stod(m[4]));
    const double d = kPi / 180;
    s.R = (Eigen::AngleAxisd(std::stod(m[5]) * d, Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(std::stod(m[6]) * d, Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(std::stod(m[7]) * d, Eigen::Vector3d::UnitX()))
              .toRotationMatrix();
    s.speed_mm_s = speed_m_s * 1000;
    out.push_back(s);
  }
  return out;
}

std::vector<Statement> read_urscript(const std::string& text) {
  const std::string pose = R"(p\[)" + kNum + ", " + kNum + ", " + kNum + ", " + kNum + ", " + kNum + ", " + kNum + R"(\])";
  const std::regex movel(R"(^  (movel|movej)\()" + pose + ", a=" + kNum + ", v=" + kNum + R"((?:, r=)" + kNum + R"()?\)$)");
  const std::regex press(R"(^  (press)\()" + pose + ", " + kNum + ", " + kNum + R"(\)$)");
  std::vector<Statement> out;
  std::istringstream lines(text);
  std::string line;
  int in_force_mode = 0;
  while (std::getline(lines, line)) {
    std::smatch m;
    Statement s;
    if (std::regex_match(line, m, movel)) {
      s.kind = m[1] == "movej" ? "joint" : "air";
      s.speed_mm_s = std::stod(m[9]) * 1000;
      EXPECT_EQ(in_force_mode, 0) << "an air move inside force_mode: " << line;
    } else if (std::regex_match(line, m, press)) {
      s.kind = "press";
      s.speed_mm_s = std::stod(m[8]) * 1000;
      s.force_n = std::stod(m[9]);
      in_force_mode = 1;
    } else {
      if (line == "  end_force_mode()") in_force_mode = 0;
      EXPECT_EQ(line.find("movel(p["), std::string::npos) << "not a statement of the grammar: " << line;
      continue;
    }
    s.p_mm = 1000 * Eigen::Vector3d(std::stod(m[2]), std::stod(m[3]), std::stod(m[4]));
    const Eigen::Vector3d r(std::stod(m[5]), std::stod(m[6]), std::stod(m[7]));
    s.R = r.norm() < 1e-12 ? Eigen::Matrix3d::Identity() : Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
    out.push_back(s);
  }
  EXPECT_EQ(in_force_mode, 0) << "force_mode not ended";
  return out;
}

TEST(Programs, RapidPosesSpeedsAndForcesMatchThePlan) {
  const Fixture f;
  ASSERT_GE(f.plan.spans.size(), 2u);
  const auto files = write_program(ProgramFormat::rapid, f.moves, f.info);
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(files[0].name, "program.mod");
  const std::string& text = files[0].text;
  compare(read_rapid(text), expected(f.moves, "rapid"), 9e-4, 3e-6);
  for (const char* needed : {"! job: job-42", "! part: P-100", "! calibration: cell 3", "! span 1 pass 1 of 2",
                             "! span 2 pass 1 of 1", "FCCalib lDeflash;", "ENDMODULE"})
    EXPECT_NE(text.find(needed), std::string::npos) << needed;
  // Force control on and off around every pass.
  std::size_t on = 0, off = 0;
  for (std::size_t at = 0; (at = text.find("FCAct ", at)) != std::string::npos; ++at) ++on;
  for (std::size_t at = 0; (at = text.find("FCDeact;", at)) != std::string::npos; ++at) ++off;
  EXPECT_EQ(on, 3u);
  EXPECT_EQ(off, 3u);
  // The same plan, the same text.
  EXPECT_EQ(write_program(ProgramFormat::rapid, f.moves, f.info)[0].text, text);
}

TEST(Programs, KrlPosesAndSpeedsMatchThePlan) {
  const Fixture f;
  const auto files = write_program(ProgramFormat::krl, f.moves, f.info);
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(files[0].name, "program.src");
  EXPECT_EQ(files[1].name, "program.dat");
  compare(read_krl(files[0].text), expected(f.moves, "krl"), 9e-4, 3e-6);
  EXPECT_NE(files[0].text.find("BASE_DATA[1] = XDEFLASH_BASE"), std::string::npos);
  EXPECT_NE(files[0].text.find("; span 2 pass 1 of 1"), std::string::npos);
  EXPECT_NE(files[0].text.find("; job: job-42"), std::string::npos);
  // The tool in the .dat: 180 mm along the flange's z.
  EXPECT_NE(files[1].text.find("DECL FRAME XDEFLASH_TOOL={X 0.000,Y 0.000,Z 180.000,A 0.0000,B 0.0000,C 0.0000}"),
            std::string::npos)
      << files[1].text;
  EXPECT_EQ(files[0].text.substr(files[0].text.size() - 4), "END\n");
}

TEST(Programs, UrscriptPosesSpeedsAndForcesMatchThePlan) {
  const Fixture f;
  const auto files = write_program(ProgramFormat::urscript, f.moves, f.info);
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(files[0].name, "program.script");
  // Metres with 6 decimals: 0.5 um rounding per coordinate, as for mm with 3.
  compare(read_urscript(files[0].text), expected(f.moves, "urscript"), 9e-4, 3e-6);
  EXPECT_NE(files[0].text.find("set_tcp(p[0.000000, 0.000000, 0.180000, 0.000000, 0.000000, 0.000000])"), std::string::npos);
  EXPECT_NE(files[0].text.find("  # span 1 pass 2 of 2"), std::string::npos);
}

TEST(Programs, KukaAnglesAndRotationVectorsRoundTrip) {
  for (const Eigen::Vector3d& abc : {Eigen::Vector3d(30, -20, 170), Eigen::Vector3d(-179, 89.9, 0), Eigen::Vector3d(0, 0, 0)}) {
    const double d = kPi / 180;
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(abc.x() * d, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(abc.y() * d, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(abc.z() * d, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    EXPECT_LT((kuka_abc_deg(R) - abc).norm(), 1e-9);
    const Eigen::Vector3d r = rotation_vector(R);
    const Eigen::Matrix3d back = r.norm() < 1e-12 ? Eigen::Matrix3d::Identity()
                                                  : Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
    EXPECT_LT((back - R).norm(), 1e-12);
  }
}

TEST(Programs, BadInputIsNamed) {
  EXPECT_THROW(write_program(ProgramFormat::rapid, {}, ProgramInfo{}), Error);
  EXPECT_THROW(parse_program_format("kuka"), Error);
  EXPECT_EQ(parse_program_format("krl"), ProgramFormat::krl);
}

}  // namespace
}  // namespace deflash::process
