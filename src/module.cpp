// Python module ocp._pinbridge: URDF text -> serialized casadi.Function objects.
#include "pinbridge.hpp"

#include "pinocchio/parsers/urdf.hpp"

#include <nanobind/nanobind.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <array>
#include <sstream>
#include <stdexcept>

namespace nb = nanobind;

namespace pinbridge
{
  // ocp._pinbridge.IKKernel, defined in ik_kernel.cpp.
  void bind_ik_kernel(nb::module_ & m);
} // namespace pinbridge

namespace
{
  pinocchio::Model parse_urdf(const std::string & urdf_xml)
  {
    pinocchio::Model model;
    try
    {
      pinocchio::urdf::buildModelFromXML(urdf_xml, model);
    }
    catch (const std::exception & e)
    {
      throw nb::value_error((std::string("invalid URDF: ") + e.what()).c_str());
    }
    if (model.nq != model.nv)
    {
      std::ostringstream msg;
      msg << "URDF model '" << model.name << "' has nq = " << model.nq << " != nv = " << model.nv
          << " (continuous, planar or free-flyer joints); only revolute and prismatic joints"
             " are supported";
      throw nb::value_error(msg.str().c_str());
    }
    if (model.nv == 0)
      throw nb::value_error(("URDF model '" + model.name + "' has no moving joint").c_str());
    return model;
  }

  std::vector<double> to_list(const Eigen::VectorXd & v)
  {
    return std::vector<double>(v.data(), v.data() + v.size());
  }

  // Everything Python needs about one (URDF, frame) pair, as plain Python objects.
  nb::dict build(const std::string & urdf_xml, const std::string & frame,
                 const std::array<double, 3> & gravity)
  {
    pinocchio::Model model = parse_urdf(urdf_xml);
    if (!model.existFrame(frame))
    {
      std::ostringstream msg;
      msg << "URDF model '" << model.name << "' has no frame named '" << frame
          << "'; frames are:";
      for (const auto & f : model.frames)
        msg << " " << f.name;
      throw nb::value_error(msg.str().c_str());
    }
    const pinocchio::FrameIndex fid = model.getFrameId(frame);
    model.gravity.linear(Eigen::Vector3d(gravity[0], gravity[1], gravity[2]));

    nb::dict out;
    out["name"] = model.name;
    out["nq"] = model.nq;
    out["nv"] = model.nv;
    std::vector<std::string> joints(model.names.begin() + 1, model.names.end());
    out["joint_names"] = joints;
    std::vector<std::string> types;
    for (std::size_t i = 1; i < model.joints.size(); ++i)
      types.push_back(model.joints[i].shortname());
    out["joint_types"] = types;
    out["position_lower"] = to_list(model.lowerPositionLimit);
    out["position_upper"] = to_list(model.upperPositionLimit);
    out["velocity"] = to_list(model.velocityLimit);
    out["effort"] = to_list(model.effortLimit);
    pinbridge::ADModel ad_model;
    try
    {
      ad_model = pinbridge::to_sx(model);
    }
    catch (const std::invalid_argument & e)
    {
      throw nb::value_error(("URDF model '" + model.name + "': " + e.what()).c_str());
    }
    out["frame_placement"] = pinbridge::frame_placement(ad_model, fid).serialize();
    out["frame_jacobian"] = pinbridge::frame_jacobian(ad_model, fid).serialize();
    out["rnea"] = pinbridge::rnea(ad_model).serialize();
    out["rnea_wrench"] = pinbridge::rnea_wrench(ad_model, fid).serialize();
    out["aba"] = pinbridge::aba(ad_model).serialize();
    out["crba"] = pinbridge::crba(ad_model).serialize();
    return out;
  }
} // namespace

NB_MODULE(_pinbridge, m)
{
  m.doc() = "Pinocchio algorithms on casadi::SX, returned as serialized casadi.Function; the\n"
            "compiled kernel of the joint-limited inverse kinematics (IKKernel)";
  m.attr("casadi_version") = CASADI_VERSION_STRING;
  m.attr("pinocchio_version") = PINOCCHIO_VERSION;
  m.def(
    "build", &build, nb::arg("urdf_xml"), nb::arg("frame"),
    nb::arg("gravity") = std::array<double, 3>{0.0, 0.0, -9.81},
    "Parse URDF text and return a dict with the model's sizes, joint names and types (Pinocchio\n"
    "short names, e.g. JointModelRZ, JointModelPrismaticUnaligned), limits and the\n"
    "serialized casadi.Function objects frame_placement, frame_jacobian, rnea, rnea_wrench,\n"
    "aba and crba for the frame named `frame`.  Raises ValueError on a bad URDF, an unknown\n"
    "frame or joints with nq != nv.");
  pinbridge::bind_ik_kernel(m);
}
