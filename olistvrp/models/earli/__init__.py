"""The EARLI agent: a batched CVRP environment, an attention policy trained
with PPO over a size curriculum, and the `earli` initializer."""
