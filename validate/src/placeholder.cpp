// The validation library (Monte Carlo reference, comparisons); sources land here.
namespace dirclust::validate {}
