"""DeepACO (Ye et al. 2023) as a complete learned pipeline: a GNN edge heatmap
guiding ant colony optimisation with local search, trained with REINFORCE.

Modules: graph (sparse kNN graph), gnn (heatmap network), ants (construction,
pheromone), model (checkpoints),
train (REINFORCE), solver (`solve_deepaco`, the solver-registry entry),
published (optional fidelity check with the published weights). The local
search is olistvrp.models.local_search with its DEEPACO_POLISH preset.
"""
