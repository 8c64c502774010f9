"""The reproduction of Kobyłka & Molenda (2013): the six cases run and analysed (reproduce.py),
the paper's claims tested as numbers (claims.py), and the HTML report (report.py, templates/)."""
