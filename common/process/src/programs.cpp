#include "deflash/process/programs.hpp"

#include <cmath>
#include <sstream>

#include <Eigen/Geometry>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"
#include "deflash/robot/calibration.hpp"

namespace deflash::process {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Printable ASCII only, and nothing that ends a comment or a string in any of the three languages.
std::string clean(const std::string& text) {
  std::string out;
  for (const char c : text) out += (c >= 32 && c < 127 && c != '"') ? c : '?';
  return out.empty() ? "-" : out;
}

std::string fx(double v, int decimals) {
  std::string s = format_fixed(v, decimals);
  if (s.find_first_not_of("-0.") == std::string::npos) s = format_fixed(0, decimals);  // no "-0.000"
  return s;
}

void check_moves(const std::vector<Move>& moves) {
  require(!moves.empty(), "program: the plan has no moves (nothing to grind)");
  for (const Move& m : moves) {
    require(!m.poses.empty(), "program: a " + std::string(name(m.kind)) + " move has no poses");
    for (const robot::Pose& p : m.poses)
      require(p.position_mm.allFinite() && std::abs(p.orientation.norm() - 1) < 1e-6,
              "program: a " + std::string(name(m.kind)) + " pose is not finite or not a unit rotation");
  }
}

struct Pass {
  const Move* approach = nullptr;
  const Move* contact = nullptr;
  const Move* retract = nullptr;
};

std::string pass_comment(const Move& contact, std::size_t pass_count) {
  std::ostringstream out;
  out << "span " << contact.span + 1 << " pass " << contact.pass + 1 << " of " << pass_count << ": feed "
      << fx(contact.speed_mm_s, 3) << " mm/s, force " << fx(contact.force_n, 1) << " N, " << contact.poses.size()
      << " poses";
  return out.str();
}

std::size_t passes_of(const std::vector<Move>& moves, std::size_t span) {
  std::size_t n = 0;
  for (const Move& m : moves)
    if (m.kind == MoveKind::contact && m.span == span) ++n;
  return n;
}

// ---- RAPID ------------------------------------------------------------------------------------------

std::string rapid_pose(const Eigen::Vector3d& p, const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() *= -1;
  return "[[" + fx(p.x(), 3) + "," + fx(p.y(), 3) + "," + fx(p.z(), 3) + "],[" + fx(q.w(), 6) + "," + fx(q.x(), 6) +
         "," + fx(q.y(), 6) + "," + fx(q.z(), 6) + "]]";
}

std::string robtarget(const robot::Pose& p) {
  const std::string pose = rapid_pose(p.position_mm, p.orientation);
  return pose.substr(0, pose.size() - 1) + ",[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]]";
}

std::string speeddata(double v) { return "[" + fx(v, 3) + ",500,5000,1000]"; }
std::string zonedata(double z) {
  return "[FALSE," + fx(z, 2) + "," + fx(z, 2) + "," + fx(z, 2) + "," + fx(0.1 * z, 3) + "," + fx(z, 2) + "," +
         fx(0.1 * z, 3) + "]";
}

std::string write_rapid(const std::vector<Move>& moves, const ProgramInfo& info) {
  std::ostringstream o;
  const Eigen::Matrix4d& T = info.T_flange_to_tcp;
  const Eigen::Matrix4d& W = info.T_workobject_to_base;
  const Eigen::Vector3d tcp = T.topRightCorner<3, 1>();
  const std::string cog = "[" + fx(tcp.x() / 2, 1) + "," + fx(tcp.y() / 2, 1) + "," + fx(tcp.z() / 2, 1) + "]";
  const std::string load = "[" + fx(info.tool_mass_kg, 2) + "," + cog + ",[1,0,0,0],0,0,0]";
  const std::string tw = " tDeflash\\WObj:=wobjDeflash;";
  o << "MODULE DeflashProcess\n"
    << "  ! deflash grinding program (plan deflash.plan/1)\n"
    << "  ! job: " << clean(info.job_id) << "\n  ! part: " << clean(info.part) << "\n  ! calibration: "
    << clean(info.calibration_id) << "\n  ! robot: " << clean(info.robot_model) << "\n"
    << "  ! units: mm, mm/s, N; targets in wobjDeflash (uframe from the calibration), tool tDeflash\n"
    << "  ! contact passes under Force Control (FCPress1LStart / FCPressL / FCPressEnd), force along z_tool\n"
    << "  PERS tooldata tDeflash:=[TRUE," << rapid_pose(tcp, Eigen::Quaterniond(Eigen::Matrix3d(T.topLeftCorner<3, 3>())))
    << "," << load << "];\n"
    << "  PERS loaddata lDeflash:=" << load << ";\n"
    << "  TASK PERS wobjdata wobjDeflash:=[FALSE,TRUE,\"\","
    << rapid_pose(W.topRightCorner<3, 1>(), Eigen::Quaterniond(Eigen::Matrix3d(W.topLeftCorner<3, 3>())))
    << ",[[0,0,0],[1,0,0,0]]];\n"
    << "  CONST zonedata zDfAir:=" << zonedata(info.air_zone_mm) << ";\n"
    << "  CONST zonedata zDfContact:=" << zonedata(info.contact_zone_mm) << ";\n";
  // One speeddata per distinct speed, named by order of appearance.
  std::vector<double> speeds;
  auto speed_name = [&](double v) {
    for (std::size_t i = 0; i < speeds.size(); ++i)
      if (std::abs(speeds[i] - v) < 5e-4) return "vDf" + std::to_string(i + 1);
    speeds.push_back(v);
    return "vDf" + std::to_string(speeds.size());
  };
  std::ostringstream body;
  bool first = true;
  for (const Move& m : moves) {
    const std::string v = speed_name(m.speed_mm_s);
    switch (m.kind) {
      case MoveKind::traverse:
        body << "    ! traverse at the safe height to span " << m.span + 1 << " pass " << m.pass + 1 << "\n";
        for (std::size_t i = 1; i < m.poses.size(); ++i)
          body << "    MoveL " << robtarget(m.poses[i]) << "," << v << "," << (i + 1 == m.poses.size() ? "fine" : "zDfAir")
               << "," << tw << "\n";
        break;
      case MoveKind::approach:
        if (first && info.start_joints_rad.size() == 6) {
          body << "    MoveAbsJ [[";
          for (std::size_t j = 0; j < 6; ++j) body << (j ? "," : "") << fx(info.start_joints_rad[j] * 180 / kPi, 4);
          body << "],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]]," << v << ",fine," << tw << "\n";
        } else if (first) {
          body << "    MoveJ " << robtarget(m.poses.front()) << "," << v << ",fine," << tw << "\n";
        }
        first = false;
        break;
      case MoveKind::contact: {
        body << "    ! " << pass_comment(m, passes_of(moves, m.span)) << "\n";
        // The approach before it: from its safe point into contact with the force ramp.
        body << "    FCAct tDeflash\\WObj:=wobjDeflash;\n";
        const Move* approach = &m - 1;
        require(&m != moves.data() && approach->kind == MoveKind::approach,
                "program: a contact move must follow its approach move");
        body << "    FCPress1LStart " << robtarget(m.poses.front()) << "," << speed_name(approach->speed_mm_s)
             << "\\Fz:=" << fx(m.force_n, 1) << "," << fx(m.force_n / 2, 1) << ",zDfContact," << tw << "\n";
        for (std::size_t i = 1; i < m.poses.size(); ++i)
          body << "    FCPressL " << robtarget(m.poses[i]) << "," << v << "," << fx(m.force_n, 1) << ",zDfContact," << tw
               << "\n";
        break;
      }
      case MoveKind::retract:
        body << "    FCPressEnd " << robtarget(m.poses.back()) << "," << v << "," << tw << "\n";
        body << "    FCDeact;\n";
        break;
    }
  }
  for (std::size_t i = 0; i < speeds.size(); ++i)
    o << "  CONST speeddata vDf" << i + 1 << ":=" << speeddata(speeds[i]) << ";\n";
  o << "\n  PROC main()\n    ConfJ\\Off;\n    ConfL\\Off;\n    FCCalib lDeflash;\n" << body.str()
    << "  ENDPROC\nENDMODULE\n";
  return o.str();
}

// ---- KRL --------------------------------------------------------------------------------------------

std::string krl_frame(const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
  const Eigen::Vector3d abc = kuka_abc_deg(R);
  return "{X " + fx(p.x(), 3) + ",Y " + fx(p.y(), 3) + ",Z " + fx(p.z(), 3) + ",A " + fx(abc.x(), 4) + ",B " +
         fx(abc.y(), 4) + ",C " + fx(abc.z(), 4) + "}";
}
std::string krl_frame(const robot::Pose& p) { return krl_frame(p.position_mm, p.orientation.toRotationMatrix()); }
std::string krl_frame(const Eigen::Matrix4d& T) {
  return krl_frame(Eigen::Vector3d(T.topRightCorner<3, 1>()), Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
}

std::vector<ProgramFile> write_krl(const std::vector<Move>& moves, const ProgramInfo& info) {
  std::ostringstream src, dat;
  const std::string b = std::to_string(info.krl_base_index), t = std::to_string(info.krl_tool_index);
  src << "&ACCESS RVP\n&REL 1\nDEF program( )\n"
      << "; deflash grinding program (plan deflash.plan/1)\n"
      << "; job: " << clean(info.job_id) << "\n; part: " << clean(info.part) << "\n; calibration: "
      << clean(info.calibration_id) << "\n; robot: " << clean(info.robot_model) << "\n"
      << "; units: X Y Z mm, A B C deg (Rz(A) Ry(B) Rx(C)), $VEL.CP m/s, $APO.CDIS mm\n"
      << "; plain KRL has no force control: contact passes are position-controlled, forces are comments\n"
      << "BAS(#INITMOV, 0)\n"
      << "BASE_DATA[" << b << "] = XDEFLASH_BASE\nTOOL_DATA[" << t << "] = XDEFLASH_TOOL\n"
      << "$BASE = BASE_DATA[" << b << "]\n$TOOL = TOOL_DATA[" << t << "]\n"
      << "$APO.CDIS = " << fx(info.air_zone_mm, 2) << "\n";
  bool first = true;
  double current_speed = -1, current_zone = info.air_zone_mm;
  auto vel = [&](double v_mm_s) {
    if (std::abs(v_mm_s - current_speed) > 1e-9) src << "$VEL.CP = " << fx(v_mm_s / 1000, 6) << "\n";
    current_speed = v_mm_s;
  };
  auto zone = [&](double z) {
    if (std::abs(z - current_zone) > 1e-9) src << "$APO.CDIS = " << fx(z, 2) << "\n";
    current_zone = z;
  };
  for (const Move& m : moves) {
    switch (m.kind) {
      case MoveKind::traverse:
        src << "; traverse at the safe height to span " << m.span + 1 << " pass " << m.pass + 1 << "\n";
        zone(info.air_zone_mm);
        vel(m.speed_mm_s);
        for (std::size_t i = 1; i < m.poses.size(); ++i)
          src << "LIN " << krl_frame(m.poses[i]) << (i + 1 == m.poses.size() ? "" : " C_DIS") << "\n";
        break;
      case MoveKind::approach:
        if (first && info.start_joints_rad.size() == 6) {
          src << "PTP {A1 " << fx(info.start_joints_rad[0] * 180 / kPi, 4);
          for (std::size_t j = 1; j < 6; ++j) src << ",A" << j + 1 << " " << fx(info.start_joints_rad[j] * 180 / kPi, 4);
          src << "}\n";
        } else if (first) {
          src << "PTP " << krl_frame(m.poses.front()) << "\n";
        }
        first = false;
        src << "; approach span " << m.span + 1 << " pass " << m.pass + 1 << "\n";
        vel(m.speed_mm_s);
        src << "LIN " << krl_frame(m.poses.back()) << "\n";
        break;
      case MoveKind::contact:
        src << "; " << pass_comment(m, passes_of(moves, m.span)) << " (force not commanded)\n";
        zone(info.contact_zone_mm);
        vel(m.speed_mm_s);
        for (std::size_t i = 1; i < m.poses.size(); ++i)
          src << "LIN " << krl_frame(m.poses[i]) << (i + 1 == m.poses.size() ? "" : " C_DIS") << "\n";
        break;
      case MoveKind::retract:
        src << "; retract\n";
        vel(m.speed_mm_s);
        src << "LIN " << krl_frame(m.poses.back()) << "\n";
        break;
    }
  }
  src << "END\n";
  dat << "&ACCESS RVP\n&REL 1\nDEFDAT program\n"
      << "; deflash: base (work object) frame in the robot's world frame and tool (TCP in the flange), mm / deg\n"
      << "DECL FRAME XDEFLASH_BASE=" << krl_frame(info.T_workobject_to_base) << "\n"
      << "DECL FRAME XDEFLASH_TOOL=" << krl_frame(info.T_flange_to_tcp) << "\n"
      << "ENDDAT\n";
  return {{"program.src", src.str()}, {"program.dat", dat.str()}};
}

// ---- URScript ---------------------------------------------------------------------------------------

std::string ur_pose(const Eigen::Vector3d& p_mm, const Eigen::Matrix3d& R) {
  const Eigen::Vector3d r = rotation_vector(R);
  return "p[" + fx(p_mm.x() / 1000, 6) + ", " + fx(p_mm.y() / 1000, 6) + ", " + fx(p_mm.z() / 1000, 6) + ", " +
         fx(r.x(), 6) + ", " + fx(r.y(), 6) + ", " + fx(r.z(), 6) + "]";
}
std::string ur_pose(const robot::Pose& p) { return ur_pose(p.position_mm, p.orientation.toRotationMatrix()); }

std::string write_urscript(const std::vector<Move>& moves, const ProgramInfo& info) {
  std::ostringstream o;
  const Eigen::Matrix4d& T = info.T_flange_to_tcp;
  o << "def deflash_program():\n"
    << "  # deflash grinding program (plan deflash.plan/1)\n"
    << "  # job: " << clean(info.job_id) << "\n  # part: " << clean(info.part) << "\n  # calibration: "
    << clean(info.calibration_id) << "\n  # robot: " << clean(info.robot_model) << "\n"
    << "  # units: poses p[x, y, z (m), rx, ry, rz (rotation vector, rad)] in the base frame, v m/s, a m/s^2, force N\n"
    << "  set_tcp(" << ur_pose(Eigen::Vector3d(T.topRightCorner<3, 1>()), Eigen::Matrix3d(T.topLeftCorner<3, 3>())) << ")\n"
    << "  set_payload(" << fx(info.tool_mass_kg, 2) << ")\n"
    << "  def press(target, speed, force):\n"
    << "    force_mode(target, [0, 0, 1, 0, 0, 0], [0.0, 0.0, force, 0.0, 0.0, 0.0], 2, [0.005, 0.005, 0.02, 0.05, 0.05, 0.05])\n"
    << "    movel(target, a=0.2, v=speed, r=" << fx(info.contact_zone_mm / 1000, 4) << ")\n"
    << "  end\n";
  bool first = true;
  for (const Move& m : moves) {
    const std::string v = fx(m.speed_mm_s / 1000, 6);
    switch (m.kind) {
      case MoveKind::traverse:
        o << "  # traverse at the safe height to span " << m.span + 1 << " pass " << m.pass + 1 << "\n";
        for (std::size_t i = 1; i < m.poses.size(); ++i)
          o << "  movel(" << ur_pose(m.poses[i]) << ", a=0.5, v=" << v << ", r="
            << (i + 1 == m.poses.size() ? "0" : fx(info.air_zone_mm / 1000, 4)) << ")\n";
        break;
      case MoveKind::approach:
        if (first && info.start_joints_rad.size() == 6) {
          o << "  movej([";
          for (std::size_t j = 0; j < 6; ++j) o << (j ? ", " : "") << fx(info.start_joints_rad[j], 6);
          o << "], a=0.5, v=0.2)\n";
        } else if (first) {
          o << "  movej(" << ur_pose(m.poses.front()) << ", a=0.5, v=0.2)\n";
        }
        first = false;
        o << "  # approach span " << m.span + 1 << " pass " << m.pass + 1 << "\n  zero_ftsensor()\n";
        o << "  movel(" << ur_pose(m.poses.back()) << ", a=0.2, v=" << v << ")\n";
        break;
      case MoveKind::contact:
        o << "  # " << pass_comment(m, passes_of(moves, m.span)) << "\n";
        for (std::size_t i = 1; i < m.poses.size(); ++i)
          o << "  press(" << ur_pose(m.poses[i]) << ", " << v << ", " << fx(m.force_n, 1) << ")\n";
        o << "  end_force_mode()\n";
        break;
      case MoveKind::retract:
        o << "  # retract\n  movel(" << ur_pose(m.poses.back()) << ", a=0.2, v=" << v << ")\n";
        break;
    }
  }
  o << "end\n";
  return o.str();
}

}  // namespace

ProgramFormat parse_program_format(const std::string& text) {
  if (text == "rapid") return ProgramFormat::rapid;
  if (text == "krl") return ProgramFormat::krl;
  if (text == "urscript") return ProgramFormat::urscript;
  throw Error("program format '" + text + "' is not known (known: rapid, krl, urscript)");
}

const char* name(ProgramFormat format) {
  switch (format) {
    case ProgramFormat::rapid: return "rapid";
    case ProgramFormat::krl: return "krl";
    case ProgramFormat::urscript: return "urscript";
  }
  return "?";
}

Eigen::Vector3d kuka_abc_deg(const Eigen::Matrix3d& R) {
  // R = Rz(A) Ry(B) Rx(C): R(2,0) = -sin B, R(1,0)/R(0,0) = tan A, R(2,1)/R(2,2) = tan C.
  const double B = std::atan2(-R(2, 0), std::hypot(R(0, 0), R(1, 0)));
  double A = 0, C = 0;
  if (std::hypot(R(0, 0), R(1, 0)) > 1e-12) {
    A = std::atan2(R(1, 0), R(0, 0));
    C = std::atan2(R(2, 1), R(2, 2));
  } else {
    A = std::atan2(-R(0, 1), R(1, 1));  // gimbal lock: C = 0
  }
  return Eigen::Vector3d(A, B, C) * 180 / kPi;
}

Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

std::vector<Move> moves_in_frame(const std::vector<Move>& moves, const Eigen::Matrix4d& T) {
  robot::check_rigid_transform(T, "program frame transform");
  std::vector<Move> out = moves;
  for (Move& m : out) m.poses = robot::transform_poses(m.poses, T);
  return out;
}

std::vector<ProgramFile> write_program(ProgramFormat format, const std::vector<Move>& moves, const ProgramInfo& info) {
  check_moves(moves);
  robot::check_rigid_transform(info.T_workobject_to_base, "program: T_workobject_to_base");
  robot::check_rigid_transform(info.T_flange_to_tcp, "program: T_flange_to_tcp");
  require(info.tool_mass_kg > 0, "program: the tool mass must be > 0 kg");
  switch (format) {
    case ProgramFormat::rapid: return {{"program.mod", write_rapid(moves, info)}};
    case ProgramFormat::krl: return write_krl(moves, info);
    case ProgramFormat::urscript: return {{"program.script", write_urscript(moves, info)}};
  }
  return {};
}

}  // namespace deflash::process
