"""The core every study shares: the paper's numbers (`paper`), its silo theory (`silo_theory`),
the records reader (`records`), statistics (`stats`), atomic writes (`output`), figure saving
(`figure`, the only core module that imports matplotlib) and text formatting (`text`)."""
