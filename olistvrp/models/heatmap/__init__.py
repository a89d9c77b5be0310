"""The learned edge heatmap that guides Clarke-Wright savings (`heat-savings` initializer).

features.py: graph and features; model.py: checkpoints and heatmaps; train.py: supervised training on
HGS solution edges and the fit of beta.
"""
