# uniform actions in the action box; null = fresh entropy, reset(seed=...) reseeds
seed: null
# fraction of the action box drawn from, toward the action 0 (the passive arm); 1 = the box
amplitude: 1.0
