"""The MuJoCo work cell: two iiwa 14 arms with Hand-E grippers and wrist F/T sensors, a
table and the appliance, built in code from published facts (DESIGN §4.5)."""
