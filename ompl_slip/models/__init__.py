"""The paper's models: slip (Eqs. 3-4), risk (Eqs. 11-13), slip datasets and the fit of Eqs. 9-10."""
