//! Which adapter a GPU run opens: `--adapter INDEX|NAME` where given, else the card a scheduler bound
//! the task to (`CUDA_VISIBLE_DEVICES`, which Slurm sets from the job's GPU allocation), else the first
//! that fits the backend. So the shards of a job array on a multi-GPU node spread over its cards.
//!
//! Vulkan does not read `CUDA_VISIBLE_DEVICES`: where the node's cgroup confines the task to its cards
//! (Slurm's `ConstrainDevices=yes`) only those are enumerated and the first is taken; where it does not
//! (more GPUs are enumerated than the variable lists), its first entry is taken as an index into the
//! GPUs in PCI bus order, which is the order `nvidia-smi` and CUDA under `CUDA_DEVICE_ORDER=PCI_BUS_ID`
//! number them. A UUID entry cannot be matched through Vulkan: then the first GPU is taken, and said.

use std::sync::Mutex;

/// What `--adapter` asked for, for the whole process (set once by the command line).
static REQUEST: Mutex<Option<String>> = Mutex::new(None);

/// Sets the `--adapter` request: an index into the adapters as `ridesweep info` lists them, or a
/// case-insensitive part of an adapter's name or PCI bus id.
pub fn set_request(request: Option<String>) {
    *REQUEST.lock().unwrap_or_else(|p| p.into_inner()) = request;
}

pub fn request() -> Option<String> {
    REQUEST.lock().unwrap_or_else(|p| p.into_inner()).clone()
}

/// What selection needs to know of an adapter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdapterFacts {
    pub name: String,
    /// A CPU-type (software) adapter: Mesa lavapipe.
    pub cpu: bool,
    /// `bus:device.function`, or empty where the driver does not say.
    pub pci_bus_id: String,
}

impl From<&wgpu::AdapterInfo> for AdapterFacts {
    fn from(info: &wgpu::AdapterInfo) -> AdapterFacts {
        AdapterFacts {
            name: info.name.clone(),
            cpu: info.device_type == wgpu::DeviceType::Cpu,
            pci_bus_id: info.device_pci_bus_id.clone(),
        }
    }
}

/// The adapter this process opens: [`select`] with this process's `--adapter` request and its
/// `CUDA_VISIBLE_DEVICES`.
pub fn choose(adapters: &[AdapterFacts], software: bool) -> Result<Option<(usize, Option<String>)>, String> {
    let visible = std::env::var("CUDA_VISIBLE_DEVICES").ok();
    select(adapters, software, request().as_deref(), visible.as_deref())
}

/// The adapter to open out of `adapters` (in enumeration order) for a software (`software`) or real
/// GPU run, given the `--adapter` request and `CUDA_VISIBLE_DEVICES`, with a line saying why where the
/// choice was not simply the first; `None` where no adapter of the kind is there. `Err` says what was
/// asked and what there is.
pub fn select(
    adapters: &[AdapterFacts],
    software: bool,
    request: Option<&str>,
    cuda_visible: Option<&str>,
) -> Result<Option<(usize, Option<String>)>, String> {
    if let Some(request) = request {
        return by_request(adapters, request).map(|i| Some((i, Some(format!("--adapter {request}")))));
    }
    let fitting: Vec<usize> = (0..adapters.len()).filter(|&i| adapters[i].cpu == software).collect();
    let Some(&first) = fitting.first() else { return Ok(None) };
    let Some(visible) = cuda_visible.map(str::trim).filter(|v| !v.is_empty() && !software) else {
        return Ok(Some((first, None)));
    };
    let listed: Vec<&str> = visible.split(',').map(str::trim).collect();
    if fitting.len() <= listed.len() {
        return Ok(Some((first, None)));
    }
    let mut by_bus = fitting.clone();
    by_bus.sort_by(|a, b| adapters[*a].pci_bus_id.cmp(&adapters[*b].pci_bus_id));
    match listed[0].parse::<usize>() {
        Ok(k) if k < by_bus.len() => Ok(Some((
            by_bus[k],
            Some(format!("CUDA_VISIBLE_DEVICES={visible}: GPU {k} of {} in PCI bus order", by_bus.len())),
        ))),
        Ok(k) => Err(format!(
            "CUDA_VISIBLE_DEVICES={visible} names GPU {k}, but Vulkan sees {} GPU(s); give --adapter",
            by_bus.len()
        )),
        Err(_) => Ok(Some((
            first,
            Some(format!(
                "CUDA_VISIBLE_DEVICES={visible} names no index (a UUID cannot be matched through Vulkan): the first GPU; give --adapter to choose"
            )),
        ))),
    }
}

/// `--adapter INDEX|NAME`: the INDEX-th adapter, or the first whose name or PCI bus id contains NAME.
fn by_request(adapters: &[AdapterFacts], request: &str) -> Result<usize, String> {
    let listing = || {
        let lines: Vec<String> = adapters
            .iter()
            .enumerate()
            .map(|(i, a)| {
                format!("{i}: {} ({})", a.name, if a.pci_bus_id.is_empty() { "no bus id" } else { &a.pci_bus_id })
            })
            .collect();
        if lines.is_empty() { "there is none".to_string() } else { format!("there are {}", lines.join("; ")) }
    };
    if request.trim().is_empty() {
        return Err(format!("--adapter is empty; give an index or part of a name or PCI bus id: {}", listing()));
    }
    if let Ok(index) = request.trim().parse::<usize>() {
        return if index < adapters.len() {
            Ok(index)
        } else {
            Err(format!("--adapter {index}: no adapter {index}; {}", listing()))
        };
    }
    let want = request.trim().to_lowercase();
    adapters
        .iter()
        .position(|a| {
            a.name.to_lowercase().contains(&want)
                || (!a.pci_bus_id.is_empty() && a.pci_bus_id.to_lowercase().contains(&want))
        })
        .ok_or_else(|| format!("--adapter {request}: no adapter's name or PCI bus id contains it; {}", listing()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node() -> Vec<AdapterFacts> {
        let gpu = |bus: &str| AdapterFacts { name: "NVIDIA H100 80GB HBM3".into(), cpu: false, pci_bus_id: bus.into() };
        vec![
            gpu("0000:c1:00.0"),
            AdapterFacts { name: "llvmpipe (LLVM 19.1.7, 256 bits)".into(), cpu: true, pci_bus_id: String::new() },
            gpu("0000:41:00.0"),
            gpu("0000:81:00.0"),
        ]
    }

    #[test]
    fn the_requested_adapter_wins() {
        let adapters = node();
        assert_eq!(select(&adapters, false, Some("3"), Some("0")).unwrap().unwrap().0, 3);
        assert_eq!(select(&adapters, false, Some("81:00"), None).unwrap().unwrap().0, 3);
        assert_eq!(select(&adapters, true, Some("LLVMpipe"), None).unwrap().unwrap().0, 1);
        let why = select(&adapters, false, Some("7"), None).unwrap_err();
        assert!(why.contains("no adapter 7") && why.contains("2: NVIDIA H100 80GB HBM3 (0000:41:00.0)"), "{why}");
        assert!(select(&adapters, false, Some("radeon"), None).unwrap_err().contains("contains it"));
        assert!(select(&adapters, false, Some(" "), None).unwrap_err().contains("--adapter is empty"));
    }

    #[test]
    fn a_scheduler_binding_picks_the_card_in_pci_bus_order() {
        let adapters = node();
        // Unconfined: all three GPUs enumerate; GPU 1 in bus order is 0000:81:00.0 (adapter 3).
        assert_eq!(select(&adapters, false, None, Some("1")).unwrap().unwrap().0, 3);
        assert_eq!(select(&adapters, false, None, Some("0,1")).unwrap().unwrap().0, 2);
        assert_eq!(select(&adapters, false, None, None).unwrap().unwrap().0, 0);
        assert!(select(&adapters, false, None, Some("5")).unwrap_err().contains("names GPU 5"));
        let (i, why) = select(&adapters, false, None, Some("GPU-8f2c")).unwrap().unwrap();
        assert!(i == 0 && why.unwrap().contains("UUID"));
        // Confined by the cgroup: only the task's card enumerates, whatever its number.
        let confined = vec![node()[2].clone()];
        assert_eq!(select(&confined, false, None, Some("2")).unwrap().unwrap().0, 0);
        // The software adapter ignores the binding.
        assert_eq!(select(&adapters, true, None, Some("1")).unwrap().unwrap().0, 1);
        assert_eq!(select(&[], false, None, None), Ok(None));
    }
}
