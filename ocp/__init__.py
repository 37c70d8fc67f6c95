"""Two-phase predictive-simulation OCP (CasADi + IPOPT), continuation and the design study."""
