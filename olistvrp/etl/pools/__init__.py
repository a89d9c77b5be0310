"""olistvrp/etl/pools"""
