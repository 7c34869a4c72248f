"""Plant models: the paper's design model and the cable/surface contact shared by all."""
