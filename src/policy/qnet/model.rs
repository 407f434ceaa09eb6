//! A network with the variables it owns: He-normal initialisation, and the
//! safetensors format it is saved and loaded in.

use super::{QNet, QNetConfig, QNetError};
use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::collections::HashMap;
use std::path::Path;

/// Metadata key holding the JSON configuration in a weights file.
pub const CONFIG_KEY: &str = "drystack.qnet.config";
/// Metadata key naming the file format.
pub const FORMAT_KEY: &str = "drystack.format";
/// This module's weights format.
pub const FORMAT: &str = "drystack-qnet-1";

/// A network with the variables it owns: built from a config with He-normal
/// weights, or from a safetensors file.
pub struct QModel {
    /// The variables, by tensor name.
    pub varmap: VarMap,
    /// The network over them.
    pub net: QNet,
}

impl QModel {
    /// A new network with He-normal weights (std √(2 / fan-in)) and zero
    /// biases, drawn from a ChaCha8 stream seeded with `seed` in the order of
    /// the sorted tensor names, so the same seed gives the same weights.
    pub fn new(cfg: &QNetConfig, seed: u64, device: &Device) -> Result<QModel, QNetError> {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, device);
        let net = QNet::new(cfg, vb)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let data = varmap.data().lock().unwrap_or_else(|p| p.into_inner());
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        for name in names {
            let var = &data[name];
            let dims = var.dims().to_vec();
            let n: usize = dims.iter().product();
            let values = if name.ends_with(".weight") {
                let fan_in: usize = dims[1..].iter().product::<usize>().max(1);
                let normal = Normal::new(0.0f32, (2.0 / fan_in as f32).sqrt())
                    .map_err(|e| QNetError::Config(e.to_string()))?;
                (0..n).map(|_| normal.sample(&mut rng)).collect()
            } else {
                vec![0.0f32; n]
            };
            var.set(&Tensor::from_vec(values, dims, device)?)?;
        }
        drop(data);
        Ok(QModel { varmap, net })
    }

    /// Saves the weights and the configuration (in the metadata) as
    /// safetensors, through a temporary file and a rename.
    pub fn save(&self, path: &Path) -> Result<(), QNetError> {
        let file_err = |m: String| QNetError::File {
            path: path.to_path_buf(),
            message: m,
        };
        let data = self.varmap.data().lock().unwrap_or_else(|p| p.into_inner());
        let mut bytes: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
        for (name, var) in data.iter() {
            let v: Vec<f32> = var.as_tensor().flatten_all()?.to_vec1()?;
            bytes.push((
                name.clone(),
                var.dims().to_vec(),
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ));
        }
        drop(data);
        let views = bytes
            .iter()
            .map(|(n, shape, b)| {
                safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), b)
                    .map(|v| (n.clone(), v))
                    .map_err(|e| file_err(e.to_string()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let config =
            serde_json::to_string(self.net.config()).map_err(|e| file_err(e.to_string()))?;
        let metadata = HashMap::from([
            (CONFIG_KEY.to_string(), config),
            (FORMAT_KEY.to_string(), FORMAT.to_string()),
        ]);
        let out =
            safetensors::serialize(views, Some(metadata)).map_err(|e| file_err(e.to_string()))?;
        crate::rock::write_atomic(path, &out).map_err(|e| file_err(e.message))
    }

    /// Loads a network saved by [`QModel::save`]. The network is built from
    /// the file's configuration first, then every one of its tensors is
    /// taken from the file: a missing or extra tensor, a wrong shape or
    /// dtype, a truncated or foreign file, or (with `expected`) a different
    /// configuration is an error naming the problem.
    pub fn load(
        path: &Path,
        expected: Option<&QNetConfig>,
        device: &Device,
    ) -> Result<QModel, QNetError> {
        let buf = std::fs::read(path).map_err(|source| QNetError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        QModel::from_bytes(&buf, path, expected, device)
    }

    /// [`QModel::load`] from the file's bytes; `label` names them in errors.
    pub fn from_bytes(
        buf: &[u8],
        label: &Path,
        expected: Option<&QNetConfig>,
        device: &Device,
    ) -> Result<QModel, QNetError> {
        let file_err = |m: String| QNetError::File {
            path: label.to_path_buf(),
            message: m,
        };
        let st = safetensors::SafeTensors::deserialize(buf)
            .map_err(|e| file_err(format!("not a safetensors file (or truncated): {e}")))?;
        let (_, meta) = safetensors::SafeTensors::read_metadata(buf)
            .map_err(|e| file_err(format!("unreadable header: {e}")))?;
        let info = meta.metadata().clone().unwrap_or_default();
        match info.get(FORMAT_KEY) {
            Some(f) if f == FORMAT => {}
            Some(f) => return Err(file_err(format!("format {f:?}, expected {FORMAT:?}"))),
            None => {
                return Err(file_err(format!(
                    "no {FORMAT_KEY} metadata: not a drystack Q-network"
                )))
            }
        }
        let cfg: QNetConfig = serde_json::from_str(
            info.get(CONFIG_KEY)
                .ok_or_else(|| file_err(format!("no {CONFIG_KEY} metadata")))?,
        )
        .map_err(|e| file_err(format!("bad configuration metadata: {e}")))?;
        if let Some(want) = expected {
            if *want != cfg {
                return Err(file_err(format!(
                    "configuration {cfg:?} differs from the expected {want:?}"
                )));
            }
        }
        // Build the model first, so every variable it needs is known.
        let model = QModel::new(&cfg, 0, device)?;
        let data = model
            .varmap
            .data()
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        for name in &names {
            let view = st
                .tensor(name)
                .map_err(|_| file_err(format!("missing tensor {name}")))?;
            let var = &data[*name];
            if view.shape() != var.dims() {
                return Err(file_err(format!(
                    "tensor {name} has shape {:?}, the network needs {:?}",
                    view.shape(),
                    var.dims()
                )));
            }
            if view.dtype() != safetensors::Dtype::F32 {
                return Err(file_err(format!(
                    "tensor {name} is {:?}, expected F32",
                    view.dtype()
                )));
            }
            let values: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            if let Some(k) = values.iter().position(|v| !v.is_finite()) {
                return Err(file_err(format!(
                    "tensor {name} holds a non-finite value at {k}"
                )));
            }
            var.set(&Tensor::from_vec(values, var.dims(), device)?)?;
        }
        if let Some(extra) = st.names().into_iter().find(|n| !data.contains_key(*n)) {
            return Err(file_err(format!(
                "unexpected tensor {extra} (not part of this network)"
            )));
        }
        drop(data);
        Ok(model)
    }
}
