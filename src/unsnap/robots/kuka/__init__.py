"""robots/kuka"""
