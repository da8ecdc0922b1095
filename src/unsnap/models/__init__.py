"""The published robot models that control's kinematics and the simulated cell share: the
KUKA iiwa 14's kinematics and limits, the Robotiq Hand-E's dimensions and their bare MjSpec
builders (bodies, joints, geoms and sites; the simulator adds its servos and sensors)."""
