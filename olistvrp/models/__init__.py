"""olistvrp/models"""
