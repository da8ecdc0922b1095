"""Control of one arm, and of two (DESIGN §4.4): the hybrid position/impedance controller.

Modules (one concept each):
  admittance      M x'' + D x' + K x = F, exact ZOH discretisation, deadband/saturation
  defaults        the recommended admittance, with its measured stability margin
  modes           POSITION / HYBRID / LOCKED and bumpless switching
  kinematics      one arm + gripper TCP on its own MuJoCo model (never the simulator's)
  ik              damped-least-squares differential IK, null-space posture, joint limits
  ik_mink         mink's QP IK behind the same interface (the measured alternative)
  range_of_motion the "range of motion exceeded" monitor
  safety          the layer shared with hardware: cartesian_limiter, wrench_guard,
                  watchdog, input_check (none of them imports MuJoCo)
  arm_controller  ArmController: the above composed for one arm, one tick per cycle
  dual_arm_controller  two ArmControllers

Nothing is imported here, so `unsnap.control.safety` stays importable without MuJoCo.
"""
