# uniform actions in the action box; null = fresh entropy, reset(seed=...) reseeds
seed: null
