"""Tables and figures generated from the stages' metrics."""
