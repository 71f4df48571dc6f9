"""Stage 2, kinematics at a configuration: screws (Ch. 2), assembly by loop closure, the chains'
twists, J_i^-1 and J_e,i^-1, mobility. May import: model, errors, labelled."""
