use deltamix_core::mixture::Mixture;
use deltamix_core::observables::SpeciesMoments;

fn binary(phi: f64) -> Result<Mixture, deltamix_core::Error> {
    Mixture::new(2, vec![1.0, 2.0], vec![2.0, 1.0], vec![0.5, 0.5], phi, vec![0.9; 4], vec![1.0; 4], vec![1.0; 4])
}

#[test]
fn number_density_reproduces_the_solid_fraction() {
    let m = binary(0.2).unwrap();
    let n = m.number_density();
    let phi: f64 = (0..2).map(|i| std::f64::consts::PI / 4.0 * n * m.fractions[i] * m.diameters[i].powi(2)).sum();
    assert!((phi - 0.2).abs() < 1e-15);
}

#[test]
fn refuses_what_no_engine_can_run() {
    assert!(binary(-0.1).is_err());
    let bad_alpha = Mixture::new(2, vec![1.0], vec![1.0], vec![1.0], 0.0, vec![1.2], vec![0.0], vec![1.0]);
    assert!(bad_alpha.unwrap_err().to_string().starts_with("alpha"));
    let asymmetric = Mixture::new(2, vec![1.0, 1.0], vec![1.0; 2], vec![0.5; 2], 0.0, vec![0.9; 4], vec![0.0, 1.0, 2.0, 0.0], vec![1.0; 4]);
    assert!(asymmetric.unwrap_err().to_string().starts_with("delta"));
    let bad_dim = Mixture::new(4, vec![1.0], vec![1.0], vec![1.0], 0.0, vec![1.0], vec![0.0], vec![1.0]);
    assert!(bad_dim.unwrap_err().to_string().starts_with("dim"));
}

#[test]
fn species_counts_sum_to_n_and_follow_the_fractions() {
    let m = Mixture::new(3, vec![1.0; 3], vec![1.0; 3], vec![0.2, 0.3, 0.5], 0.1, vec![1.0; 9], vec![0.0; 9], vec![1.0; 9]).unwrap();
    for n in [1, 2, 3, 7, 10, 1001] {
        let counts = m.species_counts(n);
        assert_eq!(counts.iter().sum::<usize>(), n);
        for (c, x) in counts.iter().zip(&m.fractions) {
            assert!((*c as f64 - x * n as f64).abs() <= 1.0);
        }
    }
}

#[test]
fn moments_of_known_velocities() {
    // Two species in 2D: species 0 has speeds² 1 and 3, species 1 has speed² 4.
    let velocities = [1.0, 0.0, 1.0, 2f64.sqrt(), 0.0, 2.0];
    let moments = SpeciesMoments::from_flat(&velocities, &[0, 0, 1], 2, 2);
    let temperatures = moments.partial_temperatures(&[2.0, 1.0], 2);
    assert!((temperatures[0] - 2.0 * 2.0 / 2.0).abs() < 1e-15);
    assert!((temperatures[1] - 4.0 / 2.0).abs() < 1e-15);
    let kurtosis = moments.kurtosis(2);
    // ⟨v⁴⟩ = (1+9)/2 = 5, ⟨v²⟩ = 2: 2·5/(4·4) − 1 = −3/8.
    assert!((kurtosis[0] + 0.375).abs() < 1e-15);
    assert!((kurtosis[1] - (2.0 * 16.0 / (4.0 * 16.0) - 1.0)).abs() < 1e-15);
}
