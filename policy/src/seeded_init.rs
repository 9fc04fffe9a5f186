//! Seeded parameter initialization: a candle [`SimpleBackend`] over a [`VarMap`] that draws
//! each new variable's initial values from the project's ChaCha8 generator, in the order the
//! networks ask for them, instead of candle's CPU generator (`rand::rng()`, which cannot be
//! seeded). The same shape and seed give the same networks, as `torch.manual_seed` does for
//! rsl_rl: a seeded run replays from its first parameter, and a test that trains a fresh network
//! scores the same every time it runs.

use std::sync::Mutex;

use candle_core::{DType, Device, Result, Shape, Tensor, Var};
use candle_nn::init::NormalOrUniform;
use candle_nn::var_builder::SimpleBackend;
use candle_nn::{Init, VarBuilder, VarMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// A [`VarMap`] whose missing variables are created from a seeded generator.
pub struct SeededVarMap {
    vars: VarMap,
    rng: Mutex<ChaCha8Rng>,
}

impl SeededVarMap {
    /// A backend that adds its variables to `vars`, drawing them from `seed`.
    pub fn new(vars: &VarMap, seed: u64) -> SeededVarMap {
        SeededVarMap {
            vars: vars.clone(),
            rng: Mutex::new(ChaCha8Rng::seed_from_u64(seed ^ 0x0069_6e69_7469_616c)),
        }
    }

    /// A [`VarBuilder`] over this backend: what a network's constructor takes.
    pub fn builder<'a>(self, dtype: DType, device: &Device) -> VarBuilder<'a> {
        VarBuilder::from_backend(Box::new(self), dtype, device.clone())
    }

    /// The initial values of a new `shape` variable under `init`, drawn in row-major order.
    fn draw(&self, shape: &Shape, init: Init) -> Result<Vec<f64>> {
        let n = shape.elem_count();
        let mut rng = self.rng.lock().unwrap_or_else(|e| e.into_inner());
        let uniform = |rng: &mut ChaCha8Rng, lo: f64, up: f64| -> Vec<f64> {
            (0..n).map(|_| rng.random_range(lo..up)).collect()
        };
        let normal = |rng: &mut ChaCha8Rng, mean: f64, std: f64| -> Result<Vec<f64>> {
            let d = Normal::new(mean, std).map_err(candle_core::Error::wrap)?;
            Ok((0..n).map(|_| d.sample(rng)).collect())
        };
        Ok(match init {
            Init::Const(c) => vec![c; n],
            Init::Uniform { lo, up } if lo < up => uniform(&mut rng, lo, up),
            Init::Uniform { lo, .. } => vec![lo; n],
            Init::Randn { mean, stdev } => normal(&mut rng, mean, stdev)?,
            Init::Kaiming {
                dist,
                fan,
                non_linearity,
            } => {
                let std = non_linearity.gain() / (fan.for_shape(shape) as f64).sqrt();
                match dist {
                    NormalOrUniform::Uniform => {
                        let bound = 3f64.sqrt() * std;
                        uniform(&mut rng, -bound, bound)
                    }
                    NormalOrUniform::Normal => normal(&mut rng, 0.0, std)?,
                }
            }
        })
    }
}

impl SimpleBackend for SeededVarMap {
    fn get(
        &self,
        shape: Shape,
        name: &str,
        init: Init,
        dtype: DType,
        dev: &Device,
    ) -> Result<Tensor> {
        // One lock over the look-up and the insertion: a name is drawn once.
        let mut data = self.vars.data().lock().unwrap_or_else(|e| e.into_inner());
        if let Some(v) = data.get(name) {
            if v.shape() != &shape {
                candle_core::bail!("shape mismatch on {name}: {shape:?} <> {:?}", v.shape())
            }
            return Ok(v.as_tensor().clone());
        }
        let values = self.draw(&shape, init)?;
        let t = Tensor::from_vec(values, shape, dev)?.to_dtype(dtype)?;
        let var = Var::from_tensor(&t)?;
        let tensor = var.as_tensor().clone();
        data.insert(name.to_string(), var);
        Ok(tensor)
    }

    fn get_unchecked(&self, name: &str, _dtype: DType, _dev: &Device) -> Result<Tensor> {
        candle_core::bail!(
            "`{name}`: a seeded VarMap creates variables with `get`, not `get_unchecked`"
        )
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.vars
            .data()
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .contains_key(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn build(seed: u64) -> (VarMap, Vec<f32>, Vec<f32>) {
        let vars = VarMap::new();
        let vb = SeededVarMap::new(&vars, seed).builder(DType::F32, &Device::Cpu);
        let w = vb
            .get_with_hints((3, 4), "w", Init::Uniform { lo: -0.5, up: 0.5 })
            .unwrap();
        let b = vb.get_with_hints(3, "b", Init::Const(0.25)).unwrap();
        let w = w.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let b = b.to_vec1::<f32>().unwrap();
        (vars, w, b)
    }

    #[test]
    fn a_seed_gives_the_same_variables_and_another_seed_others() {
        let (vars, w1, b1) = build(7);
        let (_, w2, _) = build(7);
        let (_, w3, _) = build(8);
        assert_eq!(w1, w2);
        assert_ne!(w1, w3);
        assert!(w1.iter().all(|x| (-0.5..0.5).contains(x)), "{w1:?}");
        // Spread over the range, not a constant.
        assert!(
            w1.iter().any(|x| *x < -0.1) && w1.iter().any(|x| *x > 0.1),
            "{w1:?}"
        );
        assert_eq!(b1, vec![0.25; 3]);
        // The variables live in the map, trainable, under their names.
        assert_eq!(vars.all_vars().len(), 2);
        let stored = vars.data().lock().unwrap()["w"]
            .as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert_eq!(stored, w1);
    }

    #[test]
    fn an_existing_variable_is_returned_and_a_wrong_shape_named() {
        let vars = VarMap::new();
        let vb = SeededVarMap::new(&vars, 1).builder(DType::F32, &Device::Cpu);
        let a = vb
            .get_with_hints(
                5,
                "x",
                Init::Randn {
                    mean: 0.0,
                    stdev: 1.0,
                },
            )
            .unwrap();
        let again = vb.get_with_hints(5, "x", Init::Const(3.0)).unwrap();
        assert_eq!(a.to_vec1::<f32>().unwrap(), again.to_vec1::<f32>().unwrap());
        let e = vb.get_with_hints(6, "x", Init::Const(0.0)).unwrap_err();
        assert!(e.to_string().contains("x"), "{e}");
    }
}
