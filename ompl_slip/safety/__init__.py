"""What is safe where: per-cell risk tables, the step check, risk maps, the certified lower bound, declared input errors and their Monte-Carlo check."""
