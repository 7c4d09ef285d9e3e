"""Example 1: the Panda's TCP pose at its ready pose, from Pinocchio and from MuJoCo.

python examples/01_panda_kinematics.py
"""

import mujoco
import numpy as np
import pinocchio as pin

from robots.panda import HAND_TCP_FRAME, HOME_Q_RAD, mujoco_model, pinocchio_model

model = pinocchio_model()
data = model.createData()
pin.framesForwardKinematics(model, data, HOME_Q_RAD)
tcp = data.oMf[model.getFrameId(HAND_TCP_FRAME)]
print("joint positions [rad]:", np.round(HOME_Q_RAD, 4))
print("TCP position, world frame [m] (Pinocchio):", np.round(tcp.translation, 5))

mj_model = mujoco_model()
mj_data = mujoco.MjData(mj_model)
mj_data.qpos[:7] = HOME_Q_RAD
mujoco.mj_kinematics(mj_model, mj_data)
print("TCP position, world frame [m] (MuJoCo):   ", np.round(mj_data.site(HAND_TCP_FRAME).xpos, 5))
