namespace rallies::sim {}
