# Wood rings around a center below the square, wobbled by turbulence.
type: wood
rings: 14
