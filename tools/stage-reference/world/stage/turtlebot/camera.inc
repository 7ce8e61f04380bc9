# Stand-in for the seed's camera model, which the seed world includes but never mounts
# (the hokuyo is its only sensor); left empty so the world loads unchanged.
