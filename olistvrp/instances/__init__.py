"""olistvrp/instances"""
