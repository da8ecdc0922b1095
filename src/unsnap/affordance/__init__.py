"""affordance"""
