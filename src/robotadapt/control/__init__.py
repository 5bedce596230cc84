"""Controllers of robotadapt: computed torque, PD, adaptive laws, and gain design."""
