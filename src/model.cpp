#include "pinbridge.hpp"

#include <stdexcept>

namespace pinbridge
{
  ADModel to_sx(const Model & model)
  {
    using DoubleModel = pinocchio::ModelTpl<double, 0, JointCollectionTpl>;
    DoubleModel small;
    small.name = model.name;
    for (pinocchio::JointIndex i = 1; i < (pinocchio::JointIndex)model.njoints; ++i)
    {
      DoubleModel::JointModel joint;
      try
      {
        joint = model.joints[i]; // throws if the type is not in JointCollectionTpl
      }
      catch (const std::invalid_argument &)
      {
        throw std::invalid_argument(
          "joint '" + model.names[i] + "' is of type " + model.joints[i].shortname()
          + "; only revolute and prismatic joints are supported");
      }
      small.addJoint(model.parents[i], joint, model.jointPlacements[i], model.names[i]);
      small.appendBodyToJoint(i, model.inertias[i]);
    }
    for (std::size_t f = 1; f < model.frames.size(); ++f)
      small.addFrame(model.frames[f], false); // the joints' inertias already include the bodies
    small.armature = model.armature;
    small.gravity = model.gravity;
    return small.cast<SX>();
  }

  ADData make_data(const ADModel & model)
  {
    return ADData(model);
  }
} // namespace pinbridge
