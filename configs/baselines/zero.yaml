{}   # the passive arm: action 0, no parameters
