"""olistvrp/etl"""
