"""Stage 3, statics and stiffness: joint torques, structural compliance, the loading term, Eq. 2.43,
the PM2E Jacobian and K (Ch. 5, 6), the elastic model (its equilibrium, the exact tangent K, loads,
large deflections), finite differences, deflection, ellipsoids. May import: kinematics, model,
errors, labelled."""
