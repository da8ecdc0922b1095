"""robots/robotiq"""
