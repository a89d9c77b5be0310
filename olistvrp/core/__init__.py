"""olistvrp/core"""
