# No dispersions: every reset flies the nominal case.
kind: dispersions
name: nominal
