/* 3x3 linear algebra of the controller: symmetric matrices stored as their upper triangle
 * (11 12 13 22 23 33), the smallest eigenvalue of one, the eigenvalues of a general one. */
#ifndef CONTROL_LINALG3_H
#define CONTROL_LINALG3_H

/* The index of entry (i, j) of a symmetric 3x3 matrix in its upper-triangle storage. */
static inline int sym3(int i, int j) { return i <= j ? i * (5 - i) / 2 + j : j * (5 - j) / 2 + i; }

/* Eigenvalues of a symmetric 3x3 matrix (closed form); returns the smallest. */
double sym3_min_eig(const double p6[6]);
/* Eigenvalues of a general 3x3 matrix (row-major): one real root of the characteristic
 * polynomial by bisection + Newton, the other two from the deflated quadratic; sorted by
 * modulus, largest first, a complex pair with the positive imaginary part first. */
void eig3(const double M[9], double re[3], double im[3]);

#endif
