"""biped_zmp: robust cascade ZMP control of a SMART-actuated biped prototype."""
