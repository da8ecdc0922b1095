"""Robot and gripper backends behind one narrow interface: the MuJoCo work cell (`sim/`),
KUKA iiwa over FRI (`kuka/`) and Robotiq Hand-E over Modbus (`robotiq/`)."""
